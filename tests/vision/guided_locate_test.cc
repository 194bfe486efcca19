// Guided matching inside the binocular locator: flowers that one view's detector missed, on
// crafted pairs with hand-made detections.
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vision/flower_locator.h"

namespace anthesis::vision {
namespace {

constexpr double kBaselineMm = 48.49;
constexpr double kFocalPx = 640.0;

// A chrysanthemum-like flower: white petal disc with a textured yellow centre.
void DrawFlower(cv::Mat& image, cv::Point2d c, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  auto at = [](double x, double y) { return cv::Point(static_cast<int>(std::lround(x * 16)), static_cast<int>(std::lround(y * 16))); };
  cv::circle(image, at(c.x, c.y), 30 * 16, cv::Scalar(225, 230, 235), cv::FILLED, cv::LINE_AA, 4);
  for (int k = 0; k < 12; ++k) {  // petal gaps
    const double a = k * 3.14159265358979 / 6.0;
    cv::line(image, at(c.x + 12 * std::cos(a), c.y + 12 * std::sin(a)), at(c.x + 30 * std::cos(a), c.y + 30 * std::sin(a)),
             cv::Scalar(170, 175, 185), 1, cv::LINE_AA, 4);
  }
  cv::circle(image, at(c.x, c.y), 9 * 16, cv::Scalar(30, 190, 225), cv::FILLED, cv::LINE_AA, 4);
  for (int k = 0; k < 6; ++k) cv::circle(image, at(c.x + u(rng), c.y + u(rng)), 24, cv::Scalar(20, 120, 170), cv::FILLED, cv::LINE_AA, 4);
}

cv::Mat Background(uint32_t seed) {
  cv::Mat image(480, 640, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, cv::Scalar(20, 60, 20), cv::Scalar(80, 150, 80));
  cv::GaussianBlur(image, image, cv::Size(5, 5), 1.2);
  return image;
}

// A detection of the flower drawn at c, as the detector would report it.
FlowerDetection Detection(int id, cv::Point2d c) {
  FlowerDetection f;
  f.id = id;
  cv::ellipse2Poly(cv::Point(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y))), cv::Size(30, 30), 0, 0,
                   360, 10, f.contour);
  f.bbox = cv::boundingRect(f.contour);
  f.area_px = static_cast<int>(3.14159 * 900);
  f.pistil = c;
  f.pistil_found = true;
  f.ellipse.centre = c;
  f.ellipse.semi_major_px = 30;
  f.ellipse.semi_minor_px = 30;
  f.centre = c;
  f.score = 0.9;
  f.stamen_centroid = c;
  f.stamen_area_px = static_cast<int>(3.14159 * 81);
  return f;
}

DetectionResult Detections(cv::Size size, const std::vector<FlowerDetection>& flowers) {
  DetectionResult d;
  d.species = Species::kChrysanthemum;
  d.mask = cv::Mat(size, CV_8UC1, cv::Scalar(0));
  d.stamen_mask = cv::Mat(size, CV_8UC1, cv::Scalar(0));
  for (const FlowerDetection& f : flowers) {
    cv::drawContours(d.mask, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(255), cv::FILLED);
    cv::circle(d.stamen_mask, cv::Point(static_cast<int>(std::lround(f.pistil.x)), static_cast<int>(std::lround(f.pistil.y))), 8,
               cv::Scalar(255), cv::FILLED);
    d.flowers.push_back(f);
  }
  return d;
}

FlowerLocator MakeLocator(bool guided_matching = true) {
  const calibration::CameraModel camera = calibration::CameraModel::Ideal(640, 480, kFocalPx, 319.5, 239.5);
  auto stereo = RectifiedStereo::Create(camera, camera, Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-kBaselineMm, 0, 0)));
  EXPECT_TRUE(stereo.ok());
  LocatorOptions options;
  options.detector.species = Species::kChrysanthemum;
  options.min_depth_mm = 120.0;
  options.max_depth_mm = 700.0;
  options.guided_matching = guided_matching;
  auto locator = FlowerLocator::Create(*stereo, options);
  EXPECT_TRUE(locator.ok());
  return std::move(*locator);
}

constexpr double kDisparity = 72.3;  // 429 mm

TEST(GuidedLocate, FlowerMissedByTheRightDetectorIsMatchedAlongItsEpipolarLine) {
  cv::Mat left = Background(1);
  cv::Mat right = Background(2);
  const cv::Point2d c(400.0, 240.0);
  DrawFlower(left, c, 5);
  DrawFlower(right, c - cv::Point2d(kDisparity, 0.0), 5);
  FlowerLocator locator = MakeLocator();
  const auto result = locator.LocateBinocular(left, right, Detections(left.size(), {Detection(1, c)}),
                                              Detections(right.size(), {}));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 1u);
  const LocatedFlower& f = result->flowers[0];
  ASSERT_EQ(f.status, LocateStatus::kLocated) << f.reason;
  EXPECT_EQ(f.match_method, MatchMethod::kGuided);
  EXPECT_EQ(f.detected_in, DetectedIn::kLeft);
  EXPECT_EQ(f.right_id, -1);
  EXPECT_NEAR(f.disparity_px, kDisparity, 0.5);
  EXPECT_NEAR(f.pistil_mm.z(), kFocalPx * kBaselineMm / kDisparity, 4.0);
  EXPECT_NEAR(f.right_px.x(), c.x - kDisparity, 0.5);
  EXPECT_GT(f.match_score, 0.8);
  EXPECT_EQ(result->matched, 1);
}

TEST(GuidedLocate, FlowerMissedByTheLeftDetectorIsAddedFromTheRightView) {
  cv::Mat left = Background(3);
  cv::Mat right = Background(4);
  const cv::Point2d c(380.0, 200.0);
  DrawFlower(left, c, 7);
  DrawFlower(right, c - cv::Point2d(kDisparity, 0.0), 7);
  FlowerLocator locator = MakeLocator();
  const auto result = locator.LocateBinocular(left, right, Detections(left.size(), {}),
                                              Detections(right.size(), {Detection(1, c - cv::Point2d(kDisparity, 0.0))}));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 1u);
  const LocatedFlower& f = result->flowers[0];
  ASSERT_EQ(f.status, LocateStatus::kLocated) << f.reason;
  EXPECT_EQ(f.detected_in, DetectedIn::kRight);
  EXPECT_EQ(f.match_method, MatchMethod::kGuided);
  EXPECT_EQ(f.right_id, 1);
  EXPECT_NEAR(f.pistil_px.x(), c.x, 0.5);
  EXPECT_NEAR(f.pistil_px.y(), c.y, 0.5);
  EXPECT_NEAR(f.disparity_px, kDisparity, 0.5);
  EXPECT_EQ(result->right_only_unlocated, 0);
}

TEST(GuidedLocate, TwoLookalikesOnTheLineAreReportedAmbiguous) {
  cv::Mat left = Background(5);
  cv::Mat right = Background(6);
  const cv::Point2d c(420.0, 260.0);
  DrawFlower(left, c, 9);
  // Twins on its epipolar line, both within the working range.
  DrawFlower(right, c - cv::Point2d(kDisparity, 0.0), 9);
  DrawFlower(right, c - cv::Point2d(kDisparity + 90.0, 0.0), 9);
  FlowerLocator locator = MakeLocator();
  const auto result = locator.LocateBinocular(left, right, Detections(left.size(), {Detection(1, c)}),
                                              Detections(right.size(), {}));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 1u);
  EXPECT_EQ(result->flowers[0].status, LocateStatus::kAmbiguous) << result->flowers[0].reason;
  EXPECT_NE(result->flowers[0].reason.find("guided"), std::string::npos);
  EXPECT_EQ(result->matched, 0);
}

TEST(GuidedLocate, NothingInTheOtherViewStaysUnmatched) {
  // The right view does not show the flower at all (hidden): no guess.
  cv::Mat left = Background(7);
  const cv::Mat right = Background(8);
  const cv::Point2d c(400.0, 240.0);
  DrawFlower(left, c, 11);
  FlowerLocator locator = MakeLocator();
  const auto result = locator.LocateBinocular(left, right, Detections(left.size(), {Detection(1, c)}),
                                              Detections(right.size(), {}));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 1u);
  EXPECT_EQ(result->flowers[0].status, LocateStatus::kUnmatched);
  EXPECT_EQ(result->matched, 0);
}

TEST(GuidedLocate, OffWhenDisabled) {
  cv::Mat left = Background(1);
  cv::Mat right = Background(2);
  const cv::Point2d c(400.0, 240.0);
  DrawFlower(left, c, 5);
  DrawFlower(right, c - cv::Point2d(kDisparity, 0.0), 5);
  FlowerLocator locator = MakeLocator(/*guided_matching=*/false);
  const auto result = locator.LocateBinocular(left, right, Detections(left.size(), {Detection(1, c)}),
                                              Detections(right.size(), {}));
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->flowers[0].status, LocateStatus::kUnmatched);
}

}  // namespace
}  // namespace anthesis::vision
