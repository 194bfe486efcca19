// Approach planning for pollination (paper C): the nozzle's axis along the flower's growth axis,
// pointing at the pistil, at a standoff; a straight-line approach from further out and the same
// line back (retreat), every point of it checked for reachability with continuous joints; the
// nozzle's path kept clear of the other known flowers. The plan becomes a G-code program for the
// arm controller (joint moves in degrees, the spray action, the retreat).
//
// Frames: everything in the arm's base frame (mm). FlowerInBase converts from the carriage
// frame with the rig's carriage_from_base. The growth axis points out of the flower (the way
// it faces); the nozzle looks the other way, into the flower.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "robot/arm_kinematics.h"
#include "robot/rig_profile.h"

namespace anthesis::robot {

struct FlowerTarget {
  Eigen::Vector3d pistil_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d growth_axis = Eigen::Vector3d::UnitZ();  // unit, out of the flower
  double radius_mm = 30.0;  // extent of the corolla, for clearance checks
};

// A flower given in the carriage frame, expressed in the arm base frame.
FlowerTarget FlowerInBase(const FlowerTarget& in_carriage, const Rigid3& carriage_from_base);

struct ApproachOptions {
  double standoff_mm = 40.0;            // nozzle tip to pistil at the spray pose
  double approach_distance_mm = 80.0;   // the straight approach starts this much further out
  int approach_steps = 10;              // points checked along the approach line
  double clearance_mm = 25.0;           // from the nozzle line to another flower's corolla
  double max_joint_step_deg = 20.0;     // joint change allowed between two approach points
  double min_manipulability = 1e-4;     // keep away from singular poses
  int spin_samples = 36;                // rotations about the nozzle axis tried
  IkOptions ik;

  static ApproachOptions FromProfile(const PollinationProfile& profile);
  Status Validate() const;
};

struct ApproachPlan {
  std::vector<JointAngles> approach;  // approach start ... spray pose (approach_steps + 1 points)
  JointAngles spray{};                // at the standoff, nozzle on the growth axis
  std::vector<JointAngles> retreat;   // spray pose ... approach start
  Rigid3 base_from_tool_at_spray;
  double spin_rad = 0.0;
  double min_clearance_mm = 1e300;    // smallest corolla distance to the nozzle path
  int closest_flower = -1;            // index into `others`
  double min_manipulability = 0.0;
};

// Plans the approach to `target` from the arm's `current` joints; kUnreachable with the reason
// (the step that is out of reach or outside the limits, the flower in the way) otherwise.
Expected<ApproachPlan> PlanApproach(const ArmKinematics& arm, const FlowerTarget& target,
                                    const std::vector<FlowerTarget>& others, const JointAngles& current,
                                    const ApproachOptions& options = {});

// The plan as lines for the arm's GRBL controller: absolute joint moves (G90 G1, degrees through
// the mount's axis signs and offsets) for the approach, the spray lines, then the retreat.
Expected<std::vector<std::string>> ApproachProgram(const ApproachPlan& plan, const ArmMount& mount,
                                                   const ControllerProfile& controller,
                                                   const std::vector<std::string>& spray_lines,
                                                   double feed_deg_per_min);

// One joint move line for the arm controller (G1 in axis units from DH joint angles).
Expected<std::string> JointMoveLine(const JointAngles& q, const ArmMount& mount,
                                    const ControllerProfile& controller, double feed_deg_per_min);
// Controller axis values (degrees) -> DH joint angles, and back.
JointAngles JointsFromAxes(const std::vector<double>& axes_deg, const ArmMount& mount);
std::vector<double> AxesFromJoints(const JointAngles& q, const ArmMount& mount);

}  // namespace anthesis::robot
