// Camera-to-rig extrinsics from views of a fixed chessboard:
//  - a camera on the gantry carriage, views at several commanded gantry positions: the
//    camera-from-gantry rotation, the true travel per commanded mm of each axis (a scale
//    check of the steps/mm setting against the camera), the axes' squareness, and what the
//    motion makes observable of the translation;
//  - a camera on an arm's gripper (eye-in-hand) or watching the arm (eye-to-hand):
//    cv::calibrateHandEye, refined with Ceres on the corners.
// Intrinsics are known (a finished calibration); lengths in mm (board square in mm).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "calibration/base/expected.h"
#include "calibration/board_observation.h"
#include "calibration/camera_model.h"
#include "calibration/mono_calibration.h"
#include "calibration/rigid3.h"

namespace anthesis::calibration {

struct GantryObservation {
  Eigen::Vector3d gantry_position_mm = Eigen::Vector3d::Zero();  // commanded machine position (X Y Z)
  BoardObservation view;                                         // the fixed board seen from there
};

struct GantryCalibrationOptions {
  // The board origin in gantry coordinates, when known (touched off with the tool): with it
  // the camera's own position on the carriage becomes observable.
  std::optional<Eigen::Vector3d> board_origin_in_gantry_mm;
  bool estimate_axis_scale = true;  // fit the travel per commanded mm of each moved axis
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 1.0;
  int max_iterations = 100;
  Status Validate() const;
};

struct GantryCalibration {
  Eigen::Quaterniond camera_from_gantry = Eigen::Quaterniond::Identity();  // rotation only
  Eigen::Vector3d rotation_std_deg = Eigen::Vector3d::Constant(std::nan(""));  // angle-axis components
  // Measured carriage travel per commanded mm, per gantry axis (1 = the steps/mm setting is
  // right, NaN for an axis that did not move). Relies on the board's square size.
  Eigen::Vector3d axis_scale = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d axis_scale_std = Eigen::Vector3d::Constant(std::nan(""));
  // Multiply each axis's configured steps/mm by this to make commanded = actual travel.
  Eigen::Vector3d steps_per_mm_factor = Eigen::Vector3d::Constant(std::nan(""));
  std::array<bool, 3> axis_moved = {false, false, false};
  // Angles between the gantry axes as the camera sees them (XY, XZ, YZ; 90 = square; NaN when
  // an axis did not move).
  Eigen::Vector3d axis_angles_deg = Eigen::Vector3d::Constant(std::nan(""));
  Rigid3 camera_from_board_at_zero;  // the board seen from gantry position 0 (mm)
  // Covariance of (camera_from_gantry as angle-axis in rad, camera_from_board_at_zero's
  // translation in mm), scaled by the residuals; NaN when Ceres could not compute it.
  Eigen::Matrix<double, 6, 6> rotation_offset_covariance = Eigen::Matrix<double, 6, 6>::Constant(std::nan(""));
  // Camera centre in gantry coordinates at position 0: only with board_origin_in_gantry_mm.
  std::optional<Eigen::Vector3d> camera_in_gantry_at_zero_mm;
  std::optional<Eigen::Vector3d> camera_in_gantry_std_mm;  // from the solve alone (the origin taken as exact)
  bool translation_observable = false;
  std::string observability;  // one line: what the motion did and did not determine
  double rms_px = 0.0;
  double linear_fit_rms_mm = 0.0;  // the per-view board positions against the straight-line motion model
  std::vector<double> view_rms_px;
};

// Where the camera sits, from a solve and the board origin in gantry coordinates (touched off
// or measured; its own std dev per axis in mm): the camera centre at machine position 0,
// c = origin - R^T a, with its std dev per axis from the solve's covariance and the origin's.
struct CameraPlacement {
  Eigen::Vector3d camera_in_gantry_at_zero_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d std_mm = Eigen::Vector3d::Constant(std::nan(""));
};
CameraPlacement PlaceCamera(const GantryCalibration& solved, const Eigen::Vector3d& board_origin_in_gantry_mm,
                            double board_origin_std_mm = 0.0);

// Needs >= 3 views whose positions span at least two gantry axes.
Expected<GantryCalibration> CalibrateCameraToGantry(const CameraModel& camera, const std::vector<GantryObservation>& views,
                                                    const GantryCalibrationOptions& options = {});

enum class HandEyeSetup {
  kEyeInHand,  // camera on the gripper, board fixed in the world
  kEyeToHand,  // camera fixed in the world, board on the gripper
};
const char* HandEyeSetupName(HandEyeSetup setup);  // "eye_in_hand", "eye_to_hand"

struct HandEyeObservation {
  Rigid3 base_from_gripper;  // the arm's forward kinematics for this view (mm)
  BoardObservation view;
};

struct HandEyeOptions {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 1.0;
  int max_iterations = 100;
  Status Validate() const;
};

struct HandEyeCalibration {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  // Eye-in-hand: gripper_from_camera; eye-to-hand: base_from_camera.
  Rigid3 camera_mount;
  // Eye-in-hand: base_from_board; eye-to-hand: gripper_from_board.
  Rigid3 board_mount;
  // camera_mount as rx ry rz (angle-axis, degrees) and tx ty tz (mm), with std devs.
  std::vector<ParameterEstimate> camera_mount_parameters;
  double rms_px = 0.0;           // after the Ceres refinement
  double opencv_rms_px = 0.0;    // cv::calibrateHandEye's solution, reprojected the same way
  std::string opencv_method;     // the OpenCV method that started it
  std::vector<double> view_rms_px;
};

// Needs >= 3 views with rotations about at least two different axes.
Expected<HandEyeCalibration> CalibrateHandEye(const CameraModel& camera, const std::vector<HandEyeObservation>& views,
                                              const HandEyeOptions& options = {});

}  // namespace anthesis::calibration
