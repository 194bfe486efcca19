#include "vision/growth_axis.h"

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vision/keypoints.h"

namespace anthesis::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A planar 5-lobed flower (radius r(phi) = 14 mm (1 + lobe_depth cos(5 phi)), depth 0.2 unless
// said) whose ring centre lies
// 4 mm from the pistil A along the growth axis, drawn through `camera` into a 0/255 mask.
struct DrawnFlower {
  cv::Mat mask;
  std::vector<cv::Point> contour;
  cv::Point2d pistil_px;
  cv::Point2d centre_px;
  double orientation_deg = 0.0;  // true image angle of A -> B
  Eigen::Vector3d axis;          // true unit axis A -> B, camera frame
};

// pistil: A in the camera frame (mm). tilt_deg: angle between the axis and the direction
// from A to the camera; turn_deg: which way it leans, about that direction.
DrawnFlower DrawFlower(const calibration::CameraModel& camera, const Eigen::Vector3d& pistil, double tilt_deg,
                       double turn_deg, double lobe_phase_deg = 10.0, double lobe_depth = 0.2) {
  const Eigen::Vector3d to_camera = -pistil.normalized();
  Eigen::Vector3d e1 = to_camera.cross(Eigen::Vector3d::UnitY()).normalized();
  Eigen::Vector3d e2 = to_camera.cross(e1).normalized();
  const double t = tilt_deg * kPi / 180.0;
  const double p = turn_deg * kPi / 180.0;
  DrawnFlower f;
  f.axis = (std::cos(t) * to_camera + std::sin(t) * (std::cos(p) * e1 + std::sin(p) * e2)).normalized();
  const Eigen::Vector3d centre = pistil + 4.0 * f.axis;
  const Eigen::Vector3d u = f.axis.cross(e2.cross(f.axis).norm() > 0.1 ? e2 : e1).normalized();
  const Eigen::Vector3d v = f.axis.cross(u);
  std::vector<cv::Point> polygon;
  constexpr int kShift = 4;  // fillPoly with 1/16 px vertices
  for (int i = 0; i < 720; ++i) {
    const double phi = 2.0 * kPi * i / 720.0;
    const double r = 14.0 * (1.0 + lobe_depth * std::cos(5.0 * (phi - lobe_phase_deg * kPi / 180.0)));
    const Eigen::Vector2d px = camera.Project(centre + r * (std::cos(phi) * u + std::sin(phi) * v));
    polygon.emplace_back(static_cast<int>(std::lround(px.x() * (1 << kShift))),
                         static_cast<int>(std::lround(px.y() * (1 << kShift))));
  }
  f.mask = cv::Mat::zeros(camera.height, camera.width, CV_8UC1);
  cv::fillPoly(f.mask, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(255), cv::LINE_8, kShift);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(f.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (!contours.empty()) f.contour = contours[0];
  const Eigen::Vector2d a = camera.Project(pistil);
  const Eigen::Vector2d b = camera.Project(centre);
  f.pistil_px = {a.x(), a.y()};
  f.centre_px = {b.x(), b.y()};
  f.orientation_deg = OrientationDeg(f.pistil_px, f.centre_px);
  return f;
}

const cv::Point2d kNoArrow(std::nan(""), std::nan(""));

double AngleBetween(const cv::Vec3d& a, const Eigen::Vector3d& b) {
  const double dot = (a[0] * b.x() + a[1] * b.y() + a[2] * b.z()) / cv::norm(a) / b.norm();
  return std::acos(std::clamp(dot, -1.0, 1.0)) * 180.0 / kPi;
}

TEST(EstimateGrowthAxis, TiltedFiveLobedFlowerOffAxisThroughADistortingLens) {
  const auto camera = calibration::CameraModel::PaperC();  // strong tangential distortion
  // About 17 deg off the optical axis, up and to the left, 300 mm away.
  const DrawnFlower f = DrawFlower(camera, {-75.0, -50.0, 300.0}, 35.0, 60.0);
  ASSERT_GT(f.contour.size(), 50u);
  GrowthAxisOptions options;
  options.convex_hull = false;  // the drawn lobes are shallow: the contour's own moments
  const GrowthAxis g = EstimateGrowthAxis(f.contour, f.pistil_px, kNoArrow, &camera, options);
  ASSERT_TRUE(g.valid);
  EXPECT_TRUE(g.perspective);
  EXPECT_STREQ(g.source, "axis");
  EXPECT_LT(AngleDifferenceDeg(g.orientation_deg, f.orientation_deg), 1.5)
      << g.orientation_deg << " vs " << f.orientation_deg;
  EXPECT_NEAR(g.tilt_deg, 35.0, 2.0);
  EXPECT_GT(g.sign_confidence, 0.9);
  ASSERT_TRUE(g.axis_in_camera.has_value());
  EXPECT_LT(AngleBetween(*g.axis_in_camera, f.axis), 3.0);
  EXPECT_LT(g.asymmetry, 0.02);
}

TEST(EstimateGrowthAxis, MirroredLeanGivesTheOppositeSide) {
  const auto camera = calibration::CameraModel::PaperC();
  const Eigen::Vector3d pistil(40.0, 30.0, 280.0);
  const DrawnFlower f = DrawFlower(camera, pistil, 40.0, 20.0);
  const DrawnFlower m = DrawFlower(camera, pistil, 40.0, 200.0);  // same axis line, other side
  // The two outlines have (nearly) the same minor axis: only the side tells them apart.
  GrowthAxisOptions options;
  options.convex_hull = false;
  const GrowthAxis gf = EstimateGrowthAxis(f.contour, f.pistil_px, kNoArrow, &camera, options);
  const GrowthAxis gm = EstimateGrowthAxis(m.contour, m.pistil_px, kNoArrow, &camera, options);
  ASSERT_TRUE(gf.valid && gm.valid);
  EXPECT_GT(AngleDifferenceDeg(f.orientation_deg, m.orientation_deg), 170.0);
  EXPECT_LT(AngleDifferenceDeg(gf.orientation_deg, f.orientation_deg), 2.0);
  EXPECT_LT(AngleDifferenceDeg(gm.orientation_deg, m.orientation_deg), 2.0);
  EXPECT_LT(std::abs(std::remainder(gf.axis_deg - gm.axis_deg, 180.0)), 2.0);
}

TEST(EstimateGrowthAxis, PerspectiveCorrectionRemovesTheOffAxisElongation) {
  // A flower facing the camera (tilt 0) far off the optical axis projects elongated radially.
  const auto camera = calibration::CameraModel::Ideal(640, 480, 600.0, 320.0, 240.0);
  const DrawnFlower f = DrawFlower(camera, {110.0, 80.0, 250.0}, 0.0, 0.0);
  GrowthAxisOptions options;
  options.convex_hull = false;
  const GrowthAxis with = EstimateGrowthAxis(f.contour, f.pistil_px, kNoArrow, &camera, options);
  const GrowthAxis without = EstimateGrowthAxis(f.contour, f.pistil_px, kNoArrow, nullptr, options);
  ASSERT_TRUE(with.valid && without.valid);
  EXPECT_LT(with.tilt_deg, 6.0);
  EXPECT_GT(without.tilt_deg, with.tilt_deg + 8.0);  // ~28 deg off axis: ~1 / cos = 13 % longer
  EXPECT_FALSE(without.axis_in_camera.has_value());
}

TEST(EstimateGrowthAxis, RoundOutlineDefersToTheArrow) {
  // Facing the camera: the outline carries no direction, the arrow A -> B decides.
  const auto camera = calibration::CameraModel::Ideal(640, 480, 600.0, 320.0, 240.0);
  const DrawnFlower f = DrawFlower(camera, {0.0, 0.0, 250.0}, 2.0, 30.0);
  const cv::Point2d b = f.pistil_px + cv::Point2d(10.0 * std::cos(1.0), 10.0 * std::sin(1.0));
  const GrowthAxis g = EstimateGrowthAxis(f.contour, f.pistil_px, b, &camera, GrowthAxisOptions{});
  ASSERT_TRUE(g.valid);
  EXPECT_STREQ(g.source, "arrow");
  EXPECT_NEAR(g.orientation_deg, 1.0 * 180.0 / kPi, 1.0);
}

TEST(EstimateGrowthAxis, DegenerateInputIsInvalid) {
  const GrowthAxis g = EstimateGrowthAxis({{1, 1}, {2, 2}}, {1.0, 1.0}, kNoArrow, nullptr, GrowthAxisOptions{});
  EXPECT_FALSE(g.valid);
  EXPECT_TRUE(std::isnan(g.orientation_deg));
  GrowthAxisOptions bad;
  bad.axis_noise = -1.0;
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_TRUE(GrowthAxisOptions{}.Validate().ok());
}


// The drawn flower with everything beyond a straight leaf edge removed: the pixels whose offset
// from A along the image direction `edge_deg` exceeds `depth_px`.
DrawnFlower BiteOff(DrawnFlower f, double edge_deg, double depth_px) {
  const cv::Point2d n(std::cos(edge_deg * kPi / 180.0), std::sin(edge_deg * kPi / 180.0));
  for (int y = 0; y < f.mask.rows; ++y) {
    for (int x = 0; x < f.mask.cols; ++x) {
      if ((cv::Point2d(x, y) - f.pistil_px).dot(n) > depth_px) f.mask.at<uint8_t>(y, x) = 0;
    }
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(f.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  f.contour = contours.empty() ? std::vector<cv::Point>{} : contours[0];
  return f;
}

std::vector<cv::Point2d> HullOf(const std::vector<cv::Point>& contour) {
  std::vector<cv::Point> hull;
  cv::convexHull(contour, hull);
  return {hull.begin(), hull.end()};
}

TEST(FitAnchoredOutline, FindsTheDirectionTiltAndSideOfAWholeRing) {
  // On the optical axis (no perspective to speak of): the image is the model's frame. Lobes
  // 10 % deep, as the rendered cantaloupes' broad petals (five deep lobes leave the hull only
  // five clusters of points, which bias the fit by up to 25 deg at some phases).
  const auto camera = calibration::CameraModel::Ideal(640, 480, 600.0, 320.0, 240.0);
  for (const double turn : {60.0, 240.0}) {
    const DrawnFlower f = DrawFlower(camera, {0.0, 0.0, 250.0}, 35.0, turn, 10.0, 0.1);
    const AnchoredOutline fit = FitAnchoredOutline(HullOf(f.contour), f.pistil_px, AnchoredOutlineOptions{});
    ASSERT_TRUE(fit.valid);
    EXPECT_LT(AngleDifferenceDeg(fit.direction_deg, f.orientation_deg), 3.0) << turn;
    EXPECT_NEAR(fit.tilt_deg, 35.0, 4.0);
    EXPECT_NEAR(fit.radius_px, 600.0 * 14.0 * 1.1 / 250.0, 2.0);  // the hull runs over the lobes' tips
    EXPECT_LT(fit.cost, 0.002);
    EXPECT_GT(fit.opposite_cost, fit.cost + 0.001);  // the side is clear
    EXPECT_GT(fit.inlier_share, 0.9);
  }
}

TEST(FitAnchoredOutline, TooFewPointsOrBadOptions) {
  EXPECT_FALSE(FitAnchoredOutline({{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {0.5, 0.5}, AnchoredOutlineOptions{}).valid);
  EXPECT_FALSE(FitAnchoredOutline(std::vector<cv::Point2d>(6, cv::Point2d(2.0, 3.0)), {2.0, 3.0},
                                  AnchoredOutlineOptions{})
                   .valid);
  EXPECT_TRUE(AnchoredOutlineOptions{}.Validate().ok());
  AnchoredOutlineOptions bad;
  bad.residual_cap = 0.0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = AnchoredOutlineOptions{};
  bad.max_tilt_deg = 90.0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = AnchoredOutlineOptions{};
  bad.coarse_step_deg = 0.0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = AnchoredOutlineOptions{};
  bad.fine_step_deg = 0.0;
  EXPECT_FALSE(bad.Validate().ok());
  bad.fine_step_deg = 20.0;  // coarser than the coarse grid
  EXPECT_FALSE(bad.Validate().ok());
  GrowthAxisOptions growth;
  growth.anchored_above_asymmetry = std::nan("");
  EXPECT_FALSE(growth.Validate().ok());
  growth = GrowthAxisOptions{};
  growth.anchored_above_asymmetry = std::numeric_limits<double>::infinity();  // never: allowed
  EXPECT_TRUE(growth.Validate().ok());
  growth.anchored.residual_cap = -1.0;  // the nested options are checked too
  EXPECT_FALSE(growth.Validate().ok());
}

TEST(FitAnchoredOutline, TheCoarse12DegGridFindsWhatThe6DegGridFinds) {
  // The default coarse grid (12 deg, refined down to 0.375 deg) against session 10's grid
  // (6 deg, the same final step), both sides of the axis. On a whole ring both reach the same
  // minimum; on a bitten ring (a third cut off by a straight leaf edge) the pattern search can
  // end in different local minima, and the 12 deg grid's is the lower one here (direction
  // 0.4 / 16.1 deg off vs 6.4 / 17.3 deg for the 6 deg grid).
  const auto camera = calibration::CameraModel::Ideal(640, 480, 600.0, 320.0, 240.0);
  AnchoredOutlineOptions fine_grid;
  fine_grid.coarse_step_deg = 6.0;
  ASSERT_TRUE(fine_grid.Validate().ok());
  ASSERT_EQ(AnchoredOutlineOptions{}.coarse_step_deg, 12.0);
  for (const double turn : {60.0, 240.0}) {
    const DrawnFlower whole = DrawFlower(camera, {0.0, 0.0, 250.0}, 35.0, turn, 10.0, 0.1);
    const AnchoredOutline a = FitAnchoredOutline(HullOf(whole.contour), whole.pistil_px, AnchoredOutlineOptions{});
    const AnchoredOutline b = FitAnchoredOutline(HullOf(whole.contour), whole.pistil_px, fine_grid);
    ASSERT_TRUE(a.valid && b.valid);
    EXPECT_LT(AngleDifferenceDeg(a.direction_deg, whole.orientation_deg), 2.0) << turn;  // 0.4
    EXPECT_LT(AngleDifferenceDeg(a.direction_deg, b.direction_deg), 1.0) << turn;
    EXPECT_NEAR(a.tilt_deg, b.tilt_deg, 1.0);
    EXPECT_NEAR(a.radius_px, b.radius_px, 0.5);
    EXPECT_NEAR(a.cost, b.cost, 5e-5);
    EXPECT_GT(a.opposite_cost, a.cost + 0.002);

    const DrawnFlower bitten = BiteOff(whole, whole.orientation_deg + 60.0, 12.0);
    const AnchoredOutline c = FitAnchoredOutline(HullOf(bitten.contour), bitten.pistil_px, AnchoredOutlineOptions{});
    const AnchoredOutline d = FitAnchoredOutline(HullOf(bitten.contour), bitten.pistil_px, fine_grid);
    ASSERT_TRUE(c.valid && d.valid);
    EXPECT_LE(c.cost, d.cost + 1e-5) << turn;
    EXPECT_LT(AngleDifferenceDeg(c.direction_deg, bitten.orientation_deg), 20.0) << turn;
    EXPECT_LT(AngleDifferenceDeg(d.direction_deg, bitten.orientation_deg), 20.0) << turn;
    EXPECT_GT(c.opposite_cost, c.cost + 0.001);  // the side is right and clear in both
    EXPECT_GT(d.opposite_cost, d.cost + 0.001);
  }
}

TEST(EstimateGrowthAxis, AnOutlineBittenByALeafTakesTheAnchoredModel) {
  const auto camera = calibration::CameraModel::Ideal(640, 480, 600.0, 320.0, 240.0);
  const DrawnFlower whole = DrawFlower(camera, {20.0, -10.0, 250.0}, 35.0, 60.0, 10.0, 0.1);
  // A leaf edge across the flower, 12 px beyond A on the side 60 deg round from the growth
  // direction (about a third of the flower gone): the silhouette's centroid, moments and ellipse
  // all move off the axis.
  const DrawnFlower f = BiteOff(whole, whole.orientation_deg + 60.0, 12.0);
  ASSERT_GT(f.contour.size(), 50u);
  const GrowthAxis with = EstimateGrowthAxis(f.contour, f.pistil_px, kNoArrow, &camera, GrowthAxisOptions{});
  GrowthAxisOptions never;
  never.anchored_above_asymmetry = std::numeric_limits<double>::infinity();
  const GrowthAxis without = EstimateGrowthAxis(f.contour, f.pistil_px, kNoArrow, &camera, never);
  ASSERT_TRUE(with.valid && without.valid);
  EXPECT_GT(with.asymmetry, GrowthAxisOptions{}.anchored_above_asymmetry);
  EXPECT_STREQ(with.source, "anchored");
  ASSERT_TRUE(with.anchored.valid);
  EXPECT_LT(AngleDifferenceDeg(with.orientation_deg, f.orientation_deg), 8.0) << with.orientation_deg;  // 3.3
  EXPECT_NEAR(with.tilt_deg, 35.0, 12.0);  // the model's tilt (anchored_tilt): 26.6
  EXPECT_LT(with.anchored.cost, GrowthAxisOptions{}.anchored_max_cost);
  ASSERT_TRUE(with.axis_in_camera.has_value());
  EXPECT_LT(AngleBetween(*with.axis_in_camera, f.axis), 12.0);
  // The moments of the bitten outline alone are far off (132 deg: the side flips too).
  EXPECT_FALSE(without.anchored.valid);
  EXPECT_TRUE(std::isnan(without.anchored_deg));
  EXPECT_GT(AngleDifferenceDeg(without.orientation_deg, f.orientation_deg), 45.0) << without.orientation_deg;
}

}  // namespace
}  // namespace anthesis::vision
