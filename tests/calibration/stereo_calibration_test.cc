#include "calibration/stereo_calibration.h"

#include <gtest/gtest.h>

#include "calibration/synthetic_views.h"

namespace anthesis::calibration {
namespace {

struct Rig {
  CameraModel left = CameraModel::PaperC();
  CameraModel right = [] {
    CameraModel c = CameraModel::PaperC();
    c.fx = 828.0;
    c.fy = 829.5;
    c.cx = 322.0;
    c.cy = 238.0;
    c.distortion = {-0.05, 0.1, 0.001, -0.002, -0.05};
    return c;
  }();
  Rigid3 right_from_left{Eigen::AngleAxisd(0.03, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix(),
                         Eigen::Vector3d(-48.5, 0.6, 1.1)};
};

TEST(StereoCalibration, RecoversTheRelativePoseAndRectifies) {
  const Rig rig;
  SyntheticViewOptions options;
  options.view_count = 20;
  options.corner_noise_px = 0.2;
  options.seed = 21;
  options.max_fill = 0.6;
  auto pairs = MakeSyntheticStereoPairs(rig.left, rig.right, rig.right_from_left, ChessboardSpec{9, 6, 20.0}, options);
  ASSERT_TRUE(pairs.ok()) << pairs.error().message;
  int with_right = 0;
  for (const StereoPair& p : *pairs) with_right += p.right.has_value();
  ASSERT_GE(with_right, 10);
  auto result = CalibrateStereo(*pairs);
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_EQ(result->pairs_used, with_right);
  const Eigen::Vector3d t = result->right_from_left.translation;
  const double baseline = rig.right_from_left.translation.norm();
  ASSERT_EQ(result->pose.size(), 7u);
  EXPECT_EQ(result->pose[6].name, "baseline");
  const double baseline_sd = result->pose[6].std_dev;
  EXPECT_TRUE(std::isfinite(baseline_sd) && baseline_sd > 0) << result->covariance_note;
  EXPECT_LT(std::abs(t.norm() - baseline), std::max(4 * baseline_sd, 1e-3 * baseline));
  const double rotation_sd =
      std::sqrt(std::pow(result->pose[0].std_dev, 2) + std::pow(result->pose[1].std_dev, 2) + std::pow(result->pose[2].std_dev, 2));
  EXPECT_LT(result->right_from_left.rotation.angularDistance(rig.right_from_left.rotation) * 180 / M_PI, 4 * rotation_sd);
  EXPECT_LT(rotation_sd, 0.3);  // degrees
  EXPECT_LT(std::abs(result->right.fx / rig.right.fx - 1.0), 0.003);
  EXPECT_LT(result->rms_px, 0.35);
  EXPECT_TRUE(std::isfinite(result->opencv_rms_px));

  // Noisy corners: the rectified row difference is the corner noise (median |N(0, 0.28)|).
  EXPECT_LT(result->epipolar.median_px, 0.25);
  EXPECT_GT(result->epipolar.points, 500);
  // Exact corners: what is left is the calibration's own error.
  auto views = MakeSyntheticViews(rig.left, ChessboardSpec{9, 6, 20.0}, [&] {
    SyntheticViewOptions o = options;
    o.corner_noise_px = 0.0;
    return o;
  }());
  ASSERT_TRUE(views.ok());
  std::vector<StereoPair> truth;
  for (const SyntheticView& v : *views) {
    StereoPair p;
    p.left = v.observation;
    BoardObservation r = v.observation;
    bool inside = true;
    for (size_t c = 0; c < r.corners_px.size(); ++c) {
      r.corners_px[c] = rig.right.Project(rig.right_from_left * (v.camera_from_board * r.board_points[c]));
      inside = inside && rig.right.InImage(r.corners_px[c]);
    }
    if (inside) p.right = r;
    truth.push_back(p);
  }
  const EpipolarStats pure = MeasureEpipolarError(result->left, result->right, result->rectification, truth);
  EXPECT_LT(pure.median_px, 0.1);

  // Rectification maps invert RectifyPixel.
  auto maps = ComputeRectificationMaps(result->left, result->right, result->rectification);
  ASSERT_TRUE(maps.ok()) << maps.error().message;
  ASSERT_EQ(maps->left_x.size(), cv::Size(640, 480));
  for (const cv::Point2i& q : {cv::Point2i(320, 240), cv::Point2i(100, 80), cv::Point2i(500, 400)}) {
    const Eigen::Vector2d source(maps->left_x.at<float>(q), maps->left_y.at<float>(q));
    const Eigen::Vector2d back = RectifyPixel(result->left, result->rectification.r1, result->rectification.p1, source);
    EXPECT_LT((back - Eigen::Vector2d(q.x, q.y)).norm(), 0.05);
  }
}

TEST(StereoCalibration, FisheyePairsToo) {
  Rig rig;
  for (CameraModel* c : {&rig.left, &rig.right}) {
    c->lens = LensModel::kFisheye;
    c->fx = c->fy = 420;
    c->distortion = {0.05, -0.02, 0.004, -0.001};
  }
  SyntheticViewOptions options;
  options.view_count = 16;
  options.max_fill = 0.55;
  auto pairs = MakeSyntheticStereoPairs(rig.left, rig.right, rig.right_from_left, ChessboardSpec{9, 6, 20.0}, options);
  ASSERT_TRUE(pairs.ok());
  SolveOptions solve;
  solve.lens = LensModel::kFisheye;
  auto result = CalibrateStereo(*pairs, solve);
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_LT((result->right_from_left.translation - rig.right_from_left.translation).norm(), 0.5);
  EXPECT_LT(result->epipolar.median_px, 0.25);
}

TEST(StereoCalibration, NeedsPairsSeenByBothCameras) {
  const Rig rig;
  SyntheticViewOptions options;
  options.view_count = 6;
  auto pairs = MakeSyntheticStereoPairs(rig.left, rig.right, rig.right_from_left, ChessboardSpec{9, 6, 20.0}, options);
  ASSERT_TRUE(pairs.ok());
  std::vector<StereoPair> left_only = *pairs;
  for (StereoPair& p : left_only) p.right.reset();
  auto result = CalibrateStereo(left_only);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().message.find("per camera"), std::string::npos) << result.error().message;
  EXPECT_FALSE(ComputeRectification(rig.left, CameraModel::Ideal(320, 240, 300, 160, 120), rig.right_from_left).ok());
}

}  // namespace
}  // namespace anthesis::calibration
