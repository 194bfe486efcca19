#include "vision/triangulation.h"

#include <random>

#include <gtest/gtest.h>

namespace anthesis::vision {
namespace {

TEST(Triangulation, RoundTripsThroughProjection) {
  const RectifiedRig rig{833.42, 316.25, 241.62, 48.49};
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> xy(-150.0, 150.0);
  std::uniform_real_distribution<double> z(150.0, 600.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d point(xy(rng), xy(rng), z(rng));
    const auto seen = ProjectRectified(rig, point);
    ASSERT_TRUE(seen.ok());
    const auto back = TriangulateRectified(rig, seen->left_px, seen->disparity_px);
    ASSERT_TRUE(back.ok());
    EXPECT_LT((*back - point).norm(), 1e-9);
    // The two-pixel form: x_r = x_l - d.
    const Eigen::Vector2d right(seen->left_px.x() - seen->disparity_px, seen->left_px.y());
    EXPECT_LT((*TriangulateRectified(rig, seen->left_px, right) - point).norm(), 1e-9);
  }
}

TEST(Triangulation, FollowsPaperHEquationNine) {
  // X = b x_l / d, Y = b y_l / d, Z = b f / d with coordinates relative to the principal point.
  const RectifiedRig rig{500.0, 0.0, 0.0, 48.49};
  const auto p = TriangulateRectified(rig, Eigen::Vector2d(120.0, -40.0), 80.0);
  ASSERT_TRUE(p.ok());
  EXPECT_DOUBLE_EQ(p->x(), 48.49 * 120.0 / 80.0);
  EXPECT_DOUBLE_EQ(p->y(), 48.49 * -40.0 / 80.0);
  EXPECT_DOUBLE_EQ(p->z(), 48.49 * 500.0 / 80.0);
  EXPECT_DOUBLE_EQ(DepthFromDisparity(rig, 80.0), p->z());
  EXPECT_DOUBLE_EQ(DisparityFromDepth(rig, p->z()), 80.0);
}

TEST(Triangulation, BadInputsAreErrors) {
  RectifiedRig rig{833.42, 316.25, 241.62, 20.0};
  EXPECT_FALSE(TriangulateRectified(rig, Eigen::Vector2d(1, 2), 0.0).ok());
  EXPECT_FALSE(TriangulateRectified(rig, Eigen::Vector2d(1, 2), -3.0).ok());
  EXPECT_FALSE(TriangulateRectified(rig, Eigen::Vector2d(std::nan(""), 2), 3.0).ok());
  rig.baseline_mm = 0.0;
  const auto zero = TriangulateRectified(rig, Eigen::Vector2d(1, 2), 3.0);
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().message.find("baseline"), std::string::npos);
  EXPECT_TRUE(std::isnan(DepthFromDisparity(rig, 0.0)));
  EXPECT_FALSE(ProjectRectified(RectifiedRig{}, Eigen::Vector3d(0, 0, -5)).ok());
}

TEST(Triangulation, CovarianceMatchesMonteCarlo) {
  const RectifiedRig rig{833.42, 316.25, 241.62, 20.0};
  const Eigen::Vector2d px(420.0, 180.0);
  const double d = 60.0;
  const TriangulationErrors errors{0.4, 0.15, 0.05};
  const auto covariance = TriangulationCovariance(rig, px, d, errors);
  ASSERT_TRUE(covariance.ok());
  std::mt19937 rng(2);
  std::normal_distribution<double> unit(0.0, 1.0);
  Eigen::Matrix3d sample = Eigen::Matrix3d::Zero();
  const Eigen::Vector3d mean = *TriangulateRectified(rig, px, d);
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    RectifiedRig r = rig;
    r.baseline_mm += errors.sigma_baseline_mm * unit(rng);
    const Eigen::Vector2d p = px + errors.sigma_pixel_px * Eigen::Vector2d(unit(rng), unit(rng));
    const Eigen::Vector3d e = *TriangulateRectified(r, p, d + errors.sigma_disparity_px * unit(rng)) - mean;
    sample += e * e.transpose() / n;
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(sample(i, i)), std::sqrt((*covariance)(i, i)), 0.03 * std::sqrt((*covariance)(i, i)));
  }
  EXPECT_NEAR(std::sqrt((*covariance)(2, 2)),
              std::hypot(DepthSigma(rig, mean.z(), errors.sigma_disparity_px), mean.z() / rig.baseline_mm * 0.05),
              1e-6);
}

TEST(Baseline, MeetsTheAccuracyWithTheSmallestBaseline) {
  BaselineRequest request;
  request.working_distance_mm = 300.0;
  request.depth_accuracy_mm = 2.0;
  request.disparity_precision_px = 0.15;
  request.focal_px = 833.42;
  const auto choice = ChooseBaseline(request);
  ASSERT_TRUE(choice.ok());
  EXPECT_TRUE(choice->feasible);
  EXPECT_NEAR(choice->baseline_mm, 300.0 * 300.0 * 0.15 / (833.42 * 2.0), 1e-9);
  EXPECT_NEAR(choice->depth_sigma_mm, 2.0, 1e-9);
  EXPECT_NEAR(choice->disparity_px, 833.42 * choice->baseline_mm / 300.0, 1e-9);
}

TEST(Baseline, ReportsWhatMakesAnAccuracyUnreachable) {
  BaselineRequest request;
  request.working_distance_mm = 600.0;
  request.depth_accuracy_mm = 0.2;  // needs a very long baseline
  request.nearest_distance_mm = 150.0;
  request.max_disparity_px = 127;
  const auto choice = ChooseBaseline(request);
  ASSERT_TRUE(choice.ok());
  EXPECT_FALSE(choice->feasible);
  EXPECT_EQ(choice->limited_by, "disparity range");
  EXPECT_NEAR(choice->max_allowed_mm, 127 * 150.0 / 833.42, 1e-9);
  EXPECT_DOUBLE_EQ(choice->baseline_mm, choice->max_allowed_mm);
  EXPECT_GT(choice->depth_sigma_mm, 0.2);

  request.max_disparity_px = 1000;
  request.max_baseline_mm = 25.0;
  const auto travel = ChooseBaseline(request);
  ASSERT_TRUE(travel.ok());
  EXPECT_EQ(travel->limited_by, "gantry travel");

  request.working_distance_mm = -1.0;
  EXPECT_FALSE(ChooseBaseline(request).ok());
}

}  // namespace
}  // namespace anthesis::vision
