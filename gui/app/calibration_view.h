// What the Calibration wizard shows: the session's board and model, the worker's latest
// snapshot (live corners, coverage, views), the solve's progress, and the finished report with
// the per-view errors, the view-removal effects and the uncertainty map.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibration/calibration_job.h"
#include "gui/app/calibration_service.h"

namespace anthesis::gui {

struct CalibrationView {
  bool active = false;
  std::string board;  // "9x6"
  double square_mm = 0.0;
  std::string model;  // pinhole5, pinhole8, fisheye
  bool stereo = false;  // a stereo pair on side-by-side frames
  bool auto_capture = false;
  std::shared_ptr<const CalibrationSnapshot> snapshot;  // null until the worker's first frame

  std::string solve_state = "idle";  // idle, running, done, failed, cancelled
  double solve_fraction = 0.0;
  std::string solve_stage;
  std::string solve_error;

  std::shared_ptr<const calibration::CalibrationReport> report;  // the last finished solve
  std::map<int, double> view_rms_px;      // view id -> inlier RMS in the solve
  std::map<int, double> view_effect_sigmas;  // view id -> shift of the intrinsics without it
  std::map<int, std::string> view_rejected;  // view id -> why the solve left it out
  // Stereo: view (pair) id -> the joint solution's RMS in the left and the right camera.
  std::map<int, std::pair<double, double>> pair_rms_px;
  cv::Mat uncertainty_bgr;                // colour uncertainty map of the report
  uint64_t report_revision = 0;
  std::vector<std::string> saved;         // files written

  nlohmann::json ToJson() const;
};

// Fills the per-view maps and the uncertainty picture from a finished report.
// Views are matched by the session's names ("view 12").
void AdoptReport(CalibrationView& view, std::shared_ptr<const calibration::CalibrationReport> report);

}  // namespace anthesis::gui
