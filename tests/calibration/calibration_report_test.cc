#include "calibration/calibration_report.h"

#include <algorithm>
#include <atomic>

#include <gtest/gtest.h>

#include "calibration/calibration_job.h"
#include "calibration/synthetic_views.h"

namespace anthesis::calibration {
namespace {

std::vector<BoardObservation> Views(int count, double noise, uint64_t seed = 4) {
  SyntheticViewOptions options;
  options.view_count = count;
  options.corner_noise_px = noise;
  options.seed = seed;
  auto views = MakeSyntheticViews(CameraModel::PaperC(), ChessboardSpec{9, 6, 25.0}, options);
  EXPECT_TRUE(views.ok());
  std::vector<BoardObservation> out;
  for (const SyntheticView& v : *views) out.push_back(v.observation);
  return out;
}

TEST(CrossValidation, HeldOutErrorIsSlightlyAboveTheFit) {
  const std::vector<BoardObservation> views = Views(15, 0.2);
  auto cv = CrossValidate(views, SolveOptions{}, 5);
  ASSERT_TRUE(cv.ok()) << cv.error().message;
  EXPECT_EQ(cv->folds, 5);
  EXPECT_EQ(cv->views.size(), 15u);
  // Corner noise 0.2 px per axis: RMS 0.28 px; held-out views also carry the fold's
  // calibration error, so a little more, never less than the training fit.
  EXPECT_GT(cv->heldout_rms_px, cv->train_rms_px);
  EXPECT_GT(cv->heldout_rms_px, 0.25);
  EXPECT_LT(cv->heldout_rms_px, 0.40);
  EXPECT_FALSE(CrossValidate(Views(3, 0.2), SolveOptions{}, 5).ok());
  EXPECT_FALSE(CrossValidate(views, SolveOptions{}, 1).ok());
}

TEST(ViewRemoval, FindsTheViewThatPullsTheSolution) {
  SyntheticViewOptions options;
  options.view_count = 14;
  options.corner_noise_px = 0.15;
  options.seed = 4;
  const CameraModel camera = CameraModel::PaperC();
  auto synthetic = MakeSyntheticViews(camera, ChessboardSpec{9, 6, 25.0}, options);
  ASSERT_TRUE(synthetic.ok());
  std::vector<BoardObservation> views;
  for (const SyntheticView& v : *synthetic) views.push_back(v.observation);
  // View 6 shows a board bowed by 1.2 mm at its corners (a warped print): no pose makes it
  // planar, so it pulls the intrinsics more than any other view.
  const SyntheticView& bowed = (*synthetic)[6];
  for (size_t c = 0; c < views[6].corners_px.size(); ++c) {
    const Eigen::Vector3d p = views[6].board_points[c];
    const double u = (p.x() - 100.0) / 100.0;
    const double v = (p.y() - 62.5) / 62.5;
    const Eigen::Vector3d warped(p.x(), p.y(), 0.6 * (u * u + v * v));
    views[6].corners_px[c] += camera.Project(bowed.camera_from_board * warped) - bowed.true_corners_px[c];
  }
  auto calibration = CalibrateMono(views);
  ASSERT_TRUE(calibration.ok());
  auto effects = ViewRemovalEffects(views, *calibration, SolveOptions{});
  ASSERT_TRUE(effects.ok()) << effects.error().message;
  ASSERT_EQ(effects->size(), 14u);
  // Sorted by influence. Every removal lets the rest fit a little better; without the bowed
  // view they fit the most better, and it is among the most influential.
  for (size_t i = 1; i < effects->size(); ++i) EXPECT_GE((*effects)[i - 1].shift_sigmas, (*effects)[i].shift_sigmas);
  const auto best_fit = std::min_element(effects->begin(), effects->end(), [](const auto& a, const auto& b) {
    return a.rms_change_px < b.rms_change_px;
  });
  EXPECT_EQ(best_fit->input_index, 6);
  EXPECT_LT(best_fit->rms_change_px, 0.0);
  EXPECT_LT(std::distance(effects->begin(), best_fit), 3);
  EXPECT_EQ(effects->front().intrinsics_change.size(), 9u);
  // A calibration from other views is refused.
  EXPECT_FALSE(ViewRemovalEffects(Views(5, 0.1), *calibration, SolveOptions{}).ok());
}

TEST(UncertaintyMap, IsFiniteSmallestNearTheBoardsAndShrinksWithMoreViews) {
  auto few = CalibrateMono(Views(8, 0.2, 1));
  auto many = CalibrateMono(Views(32, 0.2, 1));
  ASSERT_TRUE(few.ok() && many.ok());
  auto map_few = ComputeUncertaintyMap(*few, 500.0);
  auto map_many = ComputeUncertaintyMap(*many, 500.0);
  ASSERT_TRUE(map_few.ok()) << map_few.error().message;
  ASSERT_TRUE(map_many.ok());
  EXPECT_EQ(map_few->std_px.cols, 32);  // 640 / 20
  EXPECT_EQ(map_few->std_px.rows, 24);
  double lo = 0, hi = 0;
  cv::minMaxLoc(map_few->std_px, &lo, &hi);
  EXPECT_GT(lo, 0.0);
  EXPECT_TRUE(std::isfinite(hi));
  EXPECT_DOUBLE_EQ(hi, map_few->max_px);
  EXPECT_LE(map_few->centre_px, map_few->max_px);
  EXPECT_LT(map_many->mean_px, map_few->mean_px * 0.8);
  // The boards sit around 500 mm: far beyond them the uncertainty grows.
  auto far = ComputeUncertaintyMap(*many, 5000.0);
  ASSERT_TRUE(far.ok());
  EXPECT_GT(far->mean_px, map_many->mean_px);
  MonoCalibration no_covariance = *few;
  no_covariance.covariance.resize(0, 0);
  EXPECT_FALSE(ComputeUncertaintyMap(no_covariance, 300.0).ok());
  EXPECT_FALSE(ComputeUncertaintyMap(*few, -1.0).ok());
}

TEST(CalibrationJob, RunsEveryReportStepAndCompareswithOpenCv) {
  CalibrationJobOptions options;
  options.folds = 4;
  auto report = RunMonoCalibration(Views(12, 0.2), options);
  ASSERT_TRUE(report.ok()) << report.error().message;
  const CameraReport& camera = report->left;
  EXPECT_TRUE(camera.cross_validation.has_value());
  EXPECT_EQ(camera.view_removal.size(), 12u);
  EXPECT_TRUE(camera.uncertainty.has_value());
  ASSERT_TRUE(camera.opencv.has_value());
  // Same corners, same model, no outliers: the same optimum as OpenCV's.
  EXPECT_NEAR(camera.calibration.rms_px, camera.opencv->rms_px, 1e-3);
  EXPECT_TRUE(camera.notes.empty());
  const auto worst = WorstViewsFirst(camera.calibration);
  ASSERT_EQ(worst.size(), 12u);
  EXPECT_GE(worst.front()->rms_px, worst.back()->rms_px);
  const CalibrationFile file = MakeCalibrationFile(*report);
  ASSERT_TRUE(file.camera.has_value());
  EXPECT_EQ(file.camera_std_dev.size(), 9u);
  EXPECT_TRUE(file.Validate().ok());
}

TEST(CalibrationJob, CancellationReachesEveryStage) {
  std::atomic<bool> cancel{false};
  std::string stage_at_cancel;
  const Progress progress(
      [&](double fraction, std::string_view stage) {
        if (fraction > 0.5 && !cancel) {
          cancel = true;
          stage_at_cancel = std::string(stage);
        }
      },
      &cancel);
  auto report = RunMonoCalibration(Views(14, 0.2), CalibrationJobOptions{}, progress);
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.error().code, ErrorCode::kCancelled) << report.error().message;
  EXPECT_FALSE(stage_at_cancel.empty());
}

}  // namespace
}  // namespace anthesis::calibration
