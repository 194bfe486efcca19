// What the Calibration wizard's camera-to-rig step shows: the capture poses the wizard drives
// the gantry through, each view taken there (board found, its error after the solve), and the
// solved camera-to-gantry rotation, travel per commanded mm and axis squareness.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/rig_calibration.h"
#include "robot/rig_profile.h"
#include "calibration/rigid3.h"

namespace anthesis::gui {

struct RigCaptureView {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // commanded gantry X Y Z
  bool board_found = false;
  double rms_px = std::nan("");  // after the solve
  std::string note;              // why it was left out
};

struct RigCalibrationView {
  // idle, moving, settling, solving, done, failed, cancelled
  std::string phase = "idle";
  double fraction = 0.0;
  std::string stage;
  std::string error;
  std::string camera;               // the profile camera
  bool board_on_carriage = false;   // fixed camera, board on the carriage
  std::string intrinsics_from;      // "calibration wizard" or "rig profile"
  std::vector<Eigen::Vector3d> poses;  // planned, machine coordinates
  int visited = 0;                     // poses reached and captured
  std::vector<RigCaptureView> views;
  cv::Mat last_view_bgr;               // the last view with its corners drawn
  uint64_t revision = 0;               // increases with every new picture or result
  std::optional<calibration::GantryCalibration> result;
  std::vector<std::string> saved;

  // The board origin (its first inner corner) in gantry coordinates, touched off with the tool
  // or typed; for a board on the carriage, in carriage coordinates. With it and the solve, the
  // camera's full mounting.
  std::optional<Eigen::Vector3d> board_origin_mm;
  double board_origin_std_mm = 0.5;
  std::string board_origin_from;  // how it was given (touch-off position and tool offset, or typed)
  std::optional<calibration::CameraPlacement> placement;  // camera centre at machine zero
  // The camera's mounting as the rig profile writes it: carriage_from_camera for a camera on
  // the carriage, gantry_from_camera for a fixed one (rotation from the solve, position from
  // the placement).
  std::optional<Rigid3> mount_from_camera;
  std::string mount_key;  // "carriage_from_camera" or "gantry_from_camera"
  // The simulated rig's truth, for simulated sources only (tests and operators' checks).
  std::optional<Eigen::Vector3d> sim_board_origin_mm;
  std::optional<Rigid3> sim_mount_from_camera;  // the profile's mounting the renderer used

  // Recomputes placement and mount_from_camera from result and board_origin_mm.
  void UpdatePlacement();

  bool running() const { return phase == "moving" || phase == "settling" || phase == "solving"; }
  nlohmann::json ToJson() const;
  // The result as written by `calib_rig_save` (the same fields as `anthesis calib gantry --json`).
  nlohmann::json ResultJson() const;
  // The camera's rig-profile entry with the solved mounting (YAML text), or an error without one.
  Expected<std::string> ProfileCameraYaml(const robot::CameraProfile& camera) const;
};

// camera_from_gantry as an angle-axis rotation vector, degrees.
Eigen::Vector3d RotationVectorDeg(const Eigen::Quaterniond& rotation);

}  // namespace anthesis::gui
