// Capture poses for the hand-eye step, planned before the arm moves: from the first view of the
// board (clamped on the flange, seen by a rig camera) and the camera's nominal mounting from the
// rig profile, the flange is turned about the board's centre by a few angles about different
// axes; each pose is kept only when IK reaches it near the start, it is inside the joint limits
// and the arm controller's soft limits, and the board is predicted wholly in the image and
// facing the camera. The start pose is the first view.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/chessboard.h"
#include "calibration/rigid3.h"
#include "gui/app/rig_geometry.h"
#include "robot/arm_kinematics.h"
#include "robot/rig_profile.h"

namespace anthesis::gui {

struct HandEyePlanInput {
  std::shared_ptr<const robot::RigProfile> profile;
  robot::CameraProfile camera;
  calibration::CameraModel model;
  calibration::ChessboardSpec board;
  cv::Mat first_image;     // the board seen from the start pose
  AxisPositions gantry;    // where the carriage stands (it does not move during the step)
  robot::JointAngles start{};  // DH radians
  int views = 8;           // poses wanted, the start included (>= 4)
  double angle_deg = 15.0; // turn of the flange about the board's centre
  double feed_deg_min = 1800.0;
  double margin_px = 20.0; // every predicted corner this far inside the image
};

struct HandEyePlan {
  std::vector<robot::JointAngles> poses;  // the start first
  std::vector<std::string> lines;         // the arm controller's move to each
  std::vector<std::string> rejected;      // candidates left out, and why
  Rigid3 nominal_flange_from_board;       // from the first view and the profile's mounting
};

// base_from_camera from the profile (the camera's mounting and the arm's on the carriage).
Rigid3 NominalBaseFromCamera(const robot::RigProfile& profile, const robot::CameraProfile& camera, const AxisPositions& gantry);

Expected<HandEyePlan> PlanHandEyePoses(const HandEyePlanInput& input);

}  // namespace anthesis::gui
