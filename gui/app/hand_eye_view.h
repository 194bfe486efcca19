// The Calibration wizard's hand-eye step: the capture poses the wizard drives the arm through
// (planned from the first view so the board stays in the image, every pose inside the joint
// and soft limits), each view taken there, and the solved camera-to-arm transform
// (calibration::CalibrateHandEye: cv::calibrateHandEye refined with Ceres) with per-view
// residuals and OpenCV's own solution beside it.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/rig_calibration.h"
#include "calibration/rigid3.h"

namespace anthesis::gui {

struct HandEyeCaptureView {
  std::array<double, 6> joints_deg{};  // the arm's DH joints as reported at the capture
  bool board_found = false;
  double rms_px = std::nan("");  // after the solve
  std::string note;
};

struct HandEyeView {
  // idle, planning, moving, settling, solving, done, failed, cancelled
  std::string phase = "idle";
  double fraction = 0.0;
  std::string stage;
  std::string error;
  std::string camera;
  std::string setup = "eye_to_hand";  // the rig's cameras ride on the carriage or the frame
  std::vector<std::array<double, 6>> poses_deg;  // planned DH joints, the start first
  std::vector<std::string> rejected;             // candidate poses left out, and why
  int visited = 0;
  std::vector<HandEyeCaptureView> views;
  cv::Mat last_view_bgr;
  uint64_t revision = 0;
  std::optional<calibration::HandEyeCalibration> result;
  // The camera's mounting as the rig profile writes it (carriage_from_camera or gantry_from_camera).
  std::optional<Rigid3> mount_from_camera;
  std::string mount_key;
  // The simulated rig's truth (armboard source only): base_from_camera and flange_from_board.
  std::optional<Rigid3> sim_base_from_camera;
  std::optional<Rigid3> sim_flange_from_board;
  std::vector<std::string> saved;

  bool running() const { return phase == "planning" || phase == "moving" || phase == "settling" || phase == "solving"; }
  // The result as `calib_handeye_save` writes it (the fields of `anthesis calib handeye --json`).
  nlohmann::json ResultJson() const;
  nlohmann::json ToJson() const;
};

}  // namespace anthesis::gui
