// The simulated chessboard of the hand-eye step: a printed board clamped on the arm's flange,
// watched by a rig camera (eye-to-hand: the camera rides on the carriage beside the arm's base,
// or is fixed to the frame), so that moving the arm moves the board in the image exactly as on
// the real rig. The clamp is fixed: the board's centre 60 mm out along the flange's z, its
// printed face towards the flange's +z.
#pragma once

#include <memory>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"
#include "gui/app/rig_geometry.h"
#include "robot/arm_kinematics.h"
#include "robot/rig_profile.h"
#include "robot/sim/world.h"

namespace anthesis::gui {

struct ArmBoardTarget {
  robot::CameraProfile camera;
  Rigid3 carriage_from_base;                          // the arm's mounting
  std::shared_ptr<const robot::ArmKinematics> arm;
  Rigid3 flange_from_world;  // the chessboard world clamped on the flange
  // The truth: the board frame of calibration::ChessboardSpec (first inner corner at its
  // origin, x along the columns) on the flange.
  Rigid3 flange_from_board;

  // The chessboard world seen from the camera with the gantry at `gantry` and the arm at `q`.
  Rigid3 CameraFromWorld(const AxisPositions& gantry, const robot::JointAngles& q) const;
  // base_from_camera with the gantry at `gantry` (the truth the hand-eye step solves for).
  Rigid3 BaseFromCamera(const AxisPositions& gantry) const;
};

// Clamps the board of `board_world` (robot/sim/chessboard_scene.h) on the rig's arm.
Expected<ArmBoardTarget> ClampArmBoard(const robot::RigProfile& profile, const robot::CameraProfile& camera,
                                       const robot::sim::ChessboardTarget& board_world);

// The arm's DH joints (radians) from a PositionBoard holding them in degrees under '1'..'6'.
robot::JointAngles JointsFromBoard(const AxisPositions& board);
AxisPositions JointsToBoard(const std::array<double, 6>& joints_deg);

}  // namespace anthesis::gui
