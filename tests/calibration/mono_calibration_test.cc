#include "calibration/mono_calibration.h"

#include <atomic>

#include <gtest/gtest.h>

#include "calibration/internal/lens_projection.h"
#include "calibration/synthetic_views.h"

namespace anthesis::calibration {
namespace {

CameraModel TruthFor(LensModel lens) {
  CameraModel camera = CameraModel::PaperC();
  camera.lens = lens;
  if (lens == LensModel::kPinhole8) {
    camera.distortion = {0.1, -0.2, 0.001, -0.002, 0.05, 0.02, -0.01, 0.005};
  } else if (lens == LensModel::kFisheye) {
    camera.fx = camera.fy = 420.0;
    camera.distortion = {0.05, -0.02, 0.004, -0.001};
  } else {
    camera.distortion = {-0.21, 0.12, 0.0012, -0.0007, -0.03};
  }
  return camera;
}

std::vector<BoardObservation> Observations(const std::vector<SyntheticView>& views) {
  std::vector<BoardObservation> out;
  for (const SyntheticView& v : views) out.push_back(v.observation);
  return out;
}

class MonoLensTest : public ::testing::TestWithParam<LensModel> {};

TEST_P(MonoLensTest, TemplatedProjectionMatchesTheCameraModel) {
  const CameraModel camera = TruthFor(GetParam());
  const std::vector<double> block = [&] {
    std::vector<double> b = {camera.fx, camera.fy, camera.cx, camera.cy};
    b.insert(b.end(), camera.distortion.begin(), camera.distortion.end());
    return b;
  }();
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(10, -20, 400), Eigen::Vector3d(-150, 90, 300),
                                   Eigen::Vector3d(0, 0, 100), Eigen::Vector3d(1e-9, 0, 50)}) {
    double pixel[2];
    internal::DispatchLens(camera.lens, [&](auto tag) {
      ASSERT_TRUE(internal::ProjectPoint<decltype(tag)::value>(block.data(), p.data(), pixel));
    });
    const Eigen::Vector2d expected = camera.Project(p);
    EXPECT_NEAR(pixel[0], expected.x(), 1e-9);
    EXPECT_NEAR(pixel[1], expected.y(), 1e-9);
  }
}

TEST_P(MonoLensTest, RecoversKnownIntrinsicsFromNoisyViews) {
  const CameraModel truth = TruthFor(GetParam());
  const ChessboardSpec board{9, 6, 20.0};
  SyntheticViewOptions options;
  options.view_count = 20;
  options.corner_noise_px = 0.2;
  options.seed = 11;
  auto views = MakeSyntheticViews(truth, board, options);
  ASSERT_TRUE(views.ok()) << views.error().message;
  SolveOptions solve;
  solve.lens = GetParam();
  auto result = CalibrateMono(Observations(*views), solve);
  ASSERT_TRUE(result.ok()) << result.error().message;
  const CameraModel& camera = result->camera;
  EXPECT_LT(std::abs(camera.fx / truth.fx - 1.0), 0.002) << camera.fx;
  EXPECT_LT(std::abs(camera.fy / truth.fy - 1.0), 0.002) << camera.fy;
  // The principal point is only known to ~1-2 px from 20 views of a 9x6 board at 0.2 px noise
  // (the Cramér-Rao bound; OpenCV alone has the same spread): checked against the reported
  // standard deviation below, and over many trials in the calibration benchmark.
  EXPECT_LT(result->StdDev("cx"), 3.0);
  EXPECT_NEAR(result->rms_px, 0.2 * std::sqrt(2.0), 0.05);
  EXPECT_NEAR(result->residual_sigma_px, 0.2, 0.03);
  EXPECT_TRUE(result->rejected_views.empty());
  // Standard deviations are reported, and the truth lies within a few of them.
  ASSERT_EQ(result->intrinsics.size(), 4 + DistortionCount(GetParam()));
  for (const ParameterEstimate& p : result->intrinsics) {
    EXPECT_TRUE(std::isfinite(p.std_dev) && p.std_dev > 0) << p.name << " " << result->covariance_note;
  }
  // The truth lies within a few reported standard deviations.
  for (const char* name : {"fx", "fy", "cx", "cy"}) {
    const double truth_value = name[0] == 'f' ? (name[1] == 'x' ? truth.fx : truth.fy) : (name[1] == 'x' ? truth.cx : truth.cy);
    const double value = name[0] == 'f' ? (name[1] == 'x' ? camera.fx : camera.fy) : (name[1] == 'x' ? camera.cx : camera.cy);
    EXPECT_LT(std::abs(value - truth_value), 3.5 * result->StdDev(name)) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(AllLenses, MonoLensTest,
                         ::testing::Values(LensModel::kPinhole5, LensModel::kPinhole8, LensModel::kFisheye),
                         [](const auto& info) { return std::string(LensModelName(info.param)); });

TEST(MonoCalibration, RejectsInjectedOutlierCorners) {
  const CameraModel truth = TruthFor(LensModel::kPinhole5);
  SyntheticViewOptions options;
  options.view_count = 15;
  options.corner_noise_px = 0.15;
  options.outlier_fraction = 0.04;
  options.outlier_px = 6.0;
  options.seed = 5;
  auto views = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, options);
  ASSERT_TRUE(views.ok());
  auto result = CalibrateMono(Observations(*views));
  ASSERT_TRUE(result.ok()) << result.error().message;
  int injected = 0;
  int caught = 0;
  int false_rejections = 0;
  for (const ViewResidual& v : result->views) {
    const SyntheticView& truth_view = (*views)[static_cast<size_t>(v.input_index)];
    for (size_t c = 0; c < v.inlier.size(); ++c) {
      injected += truth_view.is_outlier[c];
      if (truth_view.is_outlier[c] && !v.inlier[c]) ++caught;
      if (!truth_view.is_outlier[c] && !v.inlier[c]) ++false_rejections;
    }
  }
  ASSERT_GT(injected, 10);
  EXPECT_EQ(caught, injected);
  EXPECT_LE(false_rejections, 3);
  EXPECT_LT(result->rms_px, 0.3);
  EXPECT_GT(result->rms_all_px, 0.8);  // the outliers are still in the all-corner figure
  EXPECT_LT(std::abs(result->camera.fx / truth.fx - 1.0), 0.002);

  // Without rejection and robust loss, the same data gives a visibly worse camera.
  SolveOptions plain;
  plain.loss = RobustLoss::kNone;
  plain.max_outlier_rounds = 0;
  auto naive = CalibrateMono(Observations(*views), plain);
  ASSERT_TRUE(naive.ok());
  EXPECT_GT(naive->rms_px, 2 * result->rms_px);
}

TEST(MonoCalibration, LeavesOutADegenerateView) {
  const CameraModel truth = TruthFor(LensModel::kPinhole5);
  SyntheticViewOptions options;
  options.view_count = 12;
  options.seed = 3;
  auto views = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, options);
  ASSERT_TRUE(views.ok());
  std::vector<BoardObservation> observations = Observations(*views);
  // View 4: corners collapsed onto a line (the board edge-on).
  for (Eigen::Vector2d& p : observations[4].corners_px) p.y() = 200.0 + 1e-3 * p.x();
  // View 8: a detection with its corner order scrambled.
  std::swap(observations[8].corners_px[3], observations[8].corners_px[40]);
  std::swap(observations[8].corners_px[10], observations[8].corners_px[30]);
  std::swap(observations[8].corners_px[0], observations[8].corners_px[53]);
  std::reverse(observations[8].corners_px.begin() + 12, observations[8].corners_px.begin() + 30);
  auto result = CalibrateMono(observations);
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->rejected_views.size(), 2u);
  EXPECT_EQ(result->rejected_views[0].input_index, 4);
  EXPECT_NE(result->rejected_views[0].reason.find("one line"), std::string::npos) << result->rejected_views[0].reason;
  EXPECT_EQ(result->rejected_views[1].input_index, 8);
  EXPECT_EQ(result->views.size(), 10u);
  EXPECT_LT(std::abs(result->camera.fx - truth.fx), 3.5 * result->StdDev("fx"));
  EXPECT_LT(result->rms_px, 0.35);
}

TEST(MonoCalibration, NeedsThreeUsableViews) {
  const CameraModel truth = TruthFor(LensModel::kPinhole5);
  SyntheticViewOptions options;
  options.view_count = 2;
  auto views = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, options);
  ASSERT_TRUE(views.ok());
  auto result = CalibrateMono(Observations(*views));
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(result.error().message.find("at least 3"), std::string::npos);
  EXPECT_FALSE(CalibrateMono({}).ok());
}

TEST(MonoCalibration, RejectsBadOptionsAndNaNCorners) {
  SolveOptions bad;
  bad.loss_scale_px = -1;
  EXPECT_FALSE(bad.Validate().ok());
  const CameraModel truth = TruthFor(LensModel::kPinhole5);
  auto views = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, SyntheticViewOptions{});
  ASSERT_TRUE(views.ok());
  std::vector<BoardObservation> observations = Observations(*views);
  observations[2].corners_px[5].x() = std::nan("");
  auto result = CalibrateMono(observations);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->rejected_views.size(), 1u);
  EXPECT_EQ(result->rejected_views[0].input_index, 2);
  EXPECT_NE(result->rejected_views[0].reason.find("non-finite"), std::string::npos);
}

TEST(MonoCalibration, CancelsWhenAsked) {
  const CameraModel truth = TruthFor(LensModel::kPinhole8);
  SyntheticViewOptions options;
  options.view_count = 25;
  auto views = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, options);
  ASSERT_TRUE(views.ok());
  std::atomic<bool> cancel{false};
  int reports = 0;
  const Progress progress(
      [&](double fraction, std::string_view) {
        ++reports;
        if (fraction > 0.15) cancel = true;  // cancel once the bundle adjustment is under way
      },
      &cancel);
  SolveOptions solve;
  solve.lens = LensModel::kPinhole8;
  auto result = CalibrateMono(Observations(*views), solve, progress);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, ErrorCode::kCancelled);
  EXPECT_GT(reports, 1);
}

TEST(MonoCalibration, ReportsProgressUpToDone) {
  auto views = MakeSyntheticViews(TruthFor(LensModel::kPinhole5), ChessboardSpec{9, 6, 25.0}, SyntheticViewOptions{});
  ASSERT_TRUE(views.ok());
  double last = -1;
  bool monotonic = true;
  const Progress progress(
      [&](double fraction, std::string_view) {
        monotonic = monotonic && fraction >= last - 1e-12;
        last = fraction;
      },
      nullptr);
  ASSERT_TRUE(CalibrateMono(Observations(*views), {}, progress).ok());
  EXPECT_TRUE(monotonic);
  EXPECT_DOUBLE_EQ(last, 1.0);
}

TEST(MonoCalibration, EstimateBoardPoseRecoversTruth) {
  const CameraModel truth = TruthFor(LensModel::kFisheye);
  SyntheticViewOptions options;
  options.view_count = 3;
  options.corner_noise_px = 0.0;
  auto views = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, options);
  ASSERT_TRUE(views.ok());
  for (const SyntheticView& view : *views) {
    auto pose = EstimateBoardPose(truth, view.observation);
    ASSERT_TRUE(pose.ok());
    EXPECT_LT((pose->translation - view.camera_from_board.translation).norm(), 1e-4);
    EXPECT_LT(pose->rotation.angularDistance(view.camera_from_board.rotation), 1e-7);
  }
}

}  // namespace
}  // namespace anthesis::calibration
