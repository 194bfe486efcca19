#include "calibration/calibration_job.h"

#include <algorithm>

#include "calibration/base/timing.h"

namespace anthesis::calibration {

Status CalibrationJobOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(solve.Validate());
  if (folds < 0 || folds == 1 || folds > 100) {
    return MakeError(ErrorCode::kInvalidArgument, "cross-validation folds must be 0 (off) or 2..100");
  }
  if (!(working_distance > 0) || !std::isfinite(working_distance)) {
    return MakeError(ErrorCode::kInvalidArgument, "working distance must be a positive number");
  }
  if (uncertainty_cell_px < 0 || uncertainty_cell_px == 1) {
    return MakeError(ErrorCode::kInvalidArgument, "uncertainty grid spacing must be 0 (off) or >= 2 pixels");
  }
  return Status::Ok();
}

std::vector<const ViewResidual*> WorstViewsFirst(const MonoCalibration& calibration) {
  std::vector<const ViewResidual*> views;
  for (const ViewResidual& v : calibration.views) views.push_back(&v);
  std::stable_sort(views.begin(), views.end(), [](const ViewResidual* a, const ViewResidual* b) { return a->rms_px > b->rms_px; });
  return views;
}

CalibrationFile MakeCalibrationFile(const CalibrationReport& report) {
  CalibrationFile file;
  const auto std_devs = [](const std::vector<ParameterEstimate>& params) {
    std::vector<double> out;
    for (const ParameterEstimate& p : params) out.push_back(p.std_dev);
    const bool all = std::all_of(out.begin(), out.end(), [](double v) { return std::isfinite(v); });
    return all ? out : std::vector<double>{};
  };
  if (report.stereo) {
    file.layout = "opencv stereo (M1 D1 M2 D2) + extrinsics (R T)";
    file.camera = report.stereo->left;
    file.right = report.stereo->right;
    file.right_from_left = report.stereo->right_from_left;
    file.rectification = report.stereo->rectification;
    file.rms_px = report.stereo->rms_px;
    file.camera_std_dev = std_devs(report.stereo->left_intrinsics);
    file.right_std_dev = std_devs(report.stereo->right_intrinsics);
  } else {
    file.layout = "opencv camera_matrix / distortion_coefficients";
    file.camera = report.left.calibration.camera;
    file.rms_px = report.left.calibration.rms_px;
    file.camera_std_dev = std_devs(report.left.calibration.intrinsics);
  }
  return file;
}

namespace {

// Everything after the solve, for one camera. Cancellation ends the job; a step that cannot
// run on these views (too few for folds, a singular covariance) becomes a note.
Status FillCameraReport(const std::vector<BoardObservation>& views, const CalibrationJobOptions& options,
                        const Progress& progress, CameraReport* report) {
  const auto stop_if_cancelled = [&](const Error& error) -> Status {
    if (error.code == ErrorCode::kCancelled) return error;
    report->notes.push_back(error.message);
    return Status::Ok();
  };
  if (options.folds >= 2) {
    auto cv = CrossValidate(views, options.solve, options.folds, progress.Sub(0.0, 0.6));
    if (cv.ok()) {
      report->cross_validation = std::move(cv).value();
    } else {
      ANTHESIS_RETURN_IF_ERROR(stop_if_cancelled(MakeError(cv.error().code, "cross-validation: " + cv.error().message)));
    }
  }
  if (options.view_removal) {
    auto effects = ViewRemovalEffects(views, report->calibration, options.solve, progress.Sub(0.6, 0.9));
    if (effects.ok()) {
      report->view_removal = std::move(effects).value();
    } else {
      ANTHESIS_RETURN_IF_ERROR(stop_if_cancelled(MakeError(effects.error().code, "view removal: " + effects.error().message)));
    }
  }
  if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "calibration cancelled");
  if (options.uncertainty_cell_px >= 2) {
    progress.Report(0.9, "uncertainty map");
    auto map = ComputeUncertaintyMap(report->calibration, options.working_distance, options.uncertainty_cell_px);
    if (map.ok()) {
      report->uncertainty = std::move(map).value();
    } else {
      report->notes.push_back("uncertainty map: " + map.error().message);
    }
  }
  if (options.compare_with_opencv) {
    progress.Report(0.95, "plain OpenCV on the same corners");
    std::vector<BoardObservation> used;
    for (const ViewResidual& v : report->calibration.views) used.push_back(views[static_cast<size_t>(v.input_index)]);
    auto baseline = PlainOpenCvCalibration(used, options.solve.lens, std::max(2, options.folds));
    if (baseline.ok()) {
      report->opencv = std::move(baseline).value();
    } else {
      report->notes.push_back("OpenCV comparison: " + baseline.error().message);
    }
  }
  progress.Report(1.0, "report done");
  return Status::Ok();
}

}  // namespace

Expected<CalibrationReport> RunMonoCalibration(const std::vector<BoardObservation>& views,
                                               const CalibrationJobOptions& options, const Progress& progress) {
  const Stopwatch timer;
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  CalibrationReport report;
  auto calibration = CalibrateMono(views, options.solve, progress.Sub(0.0, 0.3));
  if (!calibration.ok()) return calibration.error();
  report.left.calibration = std::move(calibration).value();
  ANTHESIS_RETURN_IF_ERROR(FillCameraReport(views, options, progress.Sub(0.3, 1.0), &report.left));
  report.total_ms = timer.ElapsedMs();
  return report;
}

Expected<CalibrationReport> RunStereoCalibration(const std::vector<StereoPair>& pairs,
                                                 const CalibrationJobOptions& options, const Progress& progress) {
  const Stopwatch timer;
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  auto stereo = CalibrateStereo(pairs, options.solve, progress.Sub(0.0, 0.3));
  if (!stereo.ok()) return stereo.error();
  CalibrationReport report;
  report.stereo = std::move(stereo).value();
  std::vector<BoardObservation> left_views;
  std::vector<BoardObservation> right_views;
  for (const StereoPair& p : pairs) {
    if (p.left) left_views.push_back(*p.left);
    if (p.right) right_views.push_back(*p.right);
  }
  report.left.calibration = report.stereo->left_alone;
  ANTHESIS_RETURN_IF_ERROR(FillCameraReport(left_views, options, progress.Sub(0.3, 0.65), &report.left));
  report.right.emplace();
  report.right->calibration = report.stereo->right_alone;
  ANTHESIS_RETURN_IF_ERROR(FillCameraReport(right_views, options, progress.Sub(0.65, 1.0), &*report.right));
  report.total_ms = timer.ElapsedMs();
  return report;
}

}  // namespace anthesis::calibration
