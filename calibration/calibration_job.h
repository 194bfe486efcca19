// A whole calibration as an operator runs it: the solve (mono or stereo), then its report
// (cross-validation, effect of each view, uncertainty map, plain OpenCV on the same corners),
// with progress and cancellation across every stage. The CLI and the GUI wizard both run this.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/board_observation.h"
#include "calibration/calibration_report.h"
#include "calibration/camera_file.h"
#include "calibration/mono_calibration.h"
#include "calibration/opencv_baseline.h"
#include "calibration/stereo_calibration.h"

namespace anthesis::calibration {

struct CalibrationJobOptions {
  SolveOptions solve;
  int folds = 5;                     // cross-validation folds; 0 skips it
  bool view_removal = true;          // measure the effect of removing each view
  double working_distance = 300.0;   // depth of the uncertainty map, board units (mm)
  int uncertainty_cell_px = 20;      // uncertainty grid spacing; 0 skips the map
  bool compare_with_opencv = true;   // plain OpenCV calibrateCamera on the same corners

  Status Validate() const;
};

struct CameraReport {
  MonoCalibration calibration;
  std::optional<CrossValidation> cross_validation;
  std::vector<ViewRemovalEffect> view_removal;  // largest effect first
  std::optional<UncertaintyMap> uncertainty;
  std::optional<OpenCvBaseline> opencv;         // same corners, same folds
  std::vector<std::string> notes;               // report steps that could not run, and why
};

struct CalibrationReport {
  CameraReport left;                       // the camera, or the left camera of a stereo pair
  std::optional<CameraReport> right;
  std::optional<StereoCalibration> stereo;
  double total_ms = 0.0;
};

Expected<CalibrationReport> RunMonoCalibration(const std::vector<BoardObservation>& views,
                                               const CalibrationJobOptions& options, const Progress& progress = {});

Expected<CalibrationReport> RunStereoCalibration(const std::vector<StereoPair>& pairs,
                                                 const CalibrationJobOptions& options, const Progress& progress = {});

// The calibration file of a finished job: the camera (stereo: both, the relative pose and the
// rectification), RMS and standard deviations.
CalibrationFile MakeCalibrationFile(const CalibrationReport& report);

// The used views of a calibration, worst inlier RMS first.
std::vector<const ViewResidual*> WorstViewsFirst(const MonoCalibration& calibration);

}  // namespace anthesis::calibration
