// Approach and go-to planning from a copy of what they need (the rig, the located flowers, where
// the carriage and the arm stand), so the planning runs on a worker while the UI goes on: the
// Controller takes a PlanningInputs snapshot on the UI thread and posts the result back.
#pragma once

#include <memory>
#include <vector>

#include "calibration/base/expected.h"
#include "gui/app/app_state.h"
#include "gui/app/pair_locator.h"
#include "gui/app/rig_geometry.h"
#include "robot/approach_planner.h"
#include "robot/arm_kinematics.h"
#include "robot/rig_profile.h"

namespace anthesis::gui {

struct PlanningInputs {
  std::shared_ptr<const robot::RigProfile> profile;
  std::vector<LocatedFlower> flowers;
  AxisPositions gantry;          // where the carriage stands (machine mm)
  robot::JointAngles joints{};   // the arm's current DH joints (radians)
  double arm_feed_deg_min = 1800.0;

  // Same rig, flowers, carriage and arm pose: a plan made from `other` still holds.
  bool SameAs(const PlanningInputs& other) const;
};

// The arm's kinematics for approach planning; an error on a rig without an arm or pollination settings.
Expected<robot::ArmKinematics> PlanningArm(const robot::RigProfile& profile);

// The straight approach to located flower `flower_id` with the carriage at `position` and the
// arm at the inputs' joints, clear of the other flowers; or why there is none.
Expected<robot::ApproachPlan> PlanFlowerApproachAt(const PlanningInputs& inputs, int flower_id,
                                                   const AxisPositions& position);

// Go to a flower: the gantry position that brings it into the arm's reach (the current one when
// it already is), the approach there, the arm kept clear of the flowers while the gantry moves,
// every target inside the soft limits; or why not. Phase "planned" on success.
Expected<GotoPlanView> PlanGotoMove(const PlanningInputs& inputs, int flower_id);

}  // namespace anthesis::gui
