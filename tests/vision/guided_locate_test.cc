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

// A stamenless detection as the detector reports a lit fragment of a shaded flower: a few
// petals beside the disc, no stamen region, no pistil.
FlowerDetection Fragment(int id, cv::Point2d c) {
  FlowerDetection f;
  f.id = id;
  cv::ellipse2Poly(cv::Point(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y))), cv::Size(8, 6), 0, 0, 360,
                   15, f.contour);
  f.bbox = cv::boundingRect(f.contour);
  f.area_px = static_cast<int>(3.14159 * 48);
  f.pistil = c;
  f.pistil_found = false;
  f.ellipse.centre = c;
  f.ellipse.semi_major_px = 8;
  f.ellipse.semi_minor_px = 6;
  f.centre = c;
  f.score = 0.5;
  return f;
}

// Detections whose stamen mask holds only the given flowers' stamens (`with_stamen`).
DetectionResult Detections(cv::Size size, const std::vector<FlowerDetection>& flowers,
                           const std::vector<FlowerDetection>& with_stamen) {
  DetectionResult d;
  d.species = Species::kChrysanthemum;
  d.mask = cv::Mat(size, CV_8UC1, cv::Scalar(0));
  d.stamen_mask = cv::Mat(size, CV_8UC1, cv::Scalar(0));
  for (const FlowerDetection& f : with_stamen) {
    cv::circle(d.stamen_mask, cv::Point(static_cast<int>(std::lround(f.pistil.x)), static_cast<int>(std::lround(f.pistil.y))), 8,
               cv::Scalar(255), cv::FILLED);
  }
  for (const FlowerDetection& f : flowers) {
    cv::drawContours(d.mask, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(255), cv::FILLED);
    d.flowers.push_back(f);
  }
  return d;
}

FlowerLocator MakeLocator(bool guided_matching = true, bool stamen_near_stamenless = true, bool patch_tie_break = true) {
  const calibration::CameraModel camera = calibration::CameraModel::Ideal(640, 480, kFocalPx, 319.5, 239.5);
  auto stereo = RectifiedStereo::Create(camera, camera, Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-kBaselineMm, 0, 0)));
  EXPECT_TRUE(stereo.ok());
  LocatorOptions options;
  options.detector.species = Species::kChrysanthemum;
  options.min_depth_mm = 120.0;
  options.max_depth_mm = 700.0;
  options.guided_matching = guided_matching;
  options.stamen_near_stamenless = stamen_near_stamenless;
  options.patch_tie_break = patch_tie_break;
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

TEST(NearbyStamen, AStamenlessFragmentOfAFlowerTakesTheYellowDiscBesideIt) {
  // Session 8 (dev seed 4033, flower 11): a shaded flower whose detection in both views is a lit
  // fragment of petals 18 px from its disc; the disc is outside the fragment's outline, so the
  // detector found no stamen and the flower could not be matched.
  cv::Mat left = Background(21);
  cv::Mat right = Background(22);
  const cv::Point2d c(400.0, 240.0);
  const cv::Point2d cr = c - cv::Point2d(kDisparity, 0.0);
  DrawFlower(left, c, 13);
  DrawFlower(right, cr, 13);
  const cv::Point2d beside(14.0, 12.0);
  const DetectionResult left_found = Detections(left.size(), {Fragment(1, c + beside)}, {});
  const DetectionResult right_found = Detections(right.size(), {Fragment(1, cr + beside)}, {});

  FlowerLocator locator = MakeLocator();
  const auto result = locator.LocateBinocular(left, right, left_found, right_found);
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 1u);
  const LocatedFlower& f = result->flowers[0];
  ASSERT_EQ(f.status, LocateStatus::kLocated) << f.reason;
  EXPECT_EQ(f.right_id, 1);
  EXPECT_EQ(f.detected_in, DetectedIn::kBoth);
  EXPECT_NEAR(f.pistil_px.x(), c.x, 1.0);  // the disc's centroid, not the fragment's
  EXPECT_NEAR(f.pistil_px.y(), c.y, 1.0);
  EXPECT_NEAR(f.disparity_px, kDisparity, 0.5);
  EXPECT_NEAR(f.pistil_mm.z(), kFocalPx * kBaselineMm / kDisparity, 4.0);

  // Off: nothing to match, as before.
  FlowerLocator off = MakeLocator(true, /*stamen_near_stamenless=*/false);
  const auto before = off.LocateBinocular(left, right, left_found, right_found);
  ASSERT_TRUE(before.ok());
  ASSERT_EQ(before->flowers.size(), 1u);
  EXPECT_EQ(before->flowers[0].status, LocateStatus::kUnmatched);
  EXPECT_EQ(before->matched, 0);
}

TEST(NearbyStamen, ADiscAnotherDetectionsStamenHoldsIsNotTaken) {
  // The whole flower is detected with its stamen, and a fragment of it beside it too: the disc
  // is the whole detection's; the fragment stays without a feature (no second located flower).
  cv::Mat left = Background(23);
  cv::Mat right = Background(24);
  const cv::Point2d c(380.0, 220.0);
  const cv::Point2d cr = c - cv::Point2d(kDisparity, 0.0);
  DrawFlower(left, c, 15);
  DrawFlower(right, cr, 15);
  const cv::Point2d beside(14.0, 12.0);
  const FlowerDetection whole_left = Detection(1, c);
  const FlowerDetection whole_right = Detection(1, cr);
  const auto result = MakeLocator().LocateBinocular(
      left, right, Detections(left.size(), {whole_left, Fragment(2, c + beside)}, {whole_left}),
      Detections(right.size(), {whole_right}, {whole_right}));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 2u);
  EXPECT_EQ(result->flowers[0].status, LocateStatus::kLocated) << result->flowers[0].reason;
  EXPECT_EQ(result->flowers[1].status, LocateStatus::kUnmatched);
  EXPECT_EQ(result->flowers[1].reason, "no stamen or pistil found to match");
  EXPECT_EQ(result->matched, 1);
}

TEST(PatchTieBreak, TwoStamensOnTheLineOfOneRightStamenAreToldApartByTheirPatches) {
  // Two left flowers on one row, both with the one right stamen in their disparity range (the
  // second flower is hidden in the right view): the centroid matcher has two equally
  // consistent assignments; the first flower's patch finds its own stamen there (a stem across
  // the second makes its patch unlike the right stamen's).
  cv::Mat left = Background(25);
  cv::Mat right = Background(26);
  const cv::Point2d a(380.0, 240.0);
  const cv::Point2d b(500.0, 240.0);
  DrawFlower(left, a, 17);
  DrawFlower(left, b, 19);
  const cv::Mat twins = left.clone();  // b looks like a: both patches find the right stamen
  cv::line(left, b + cv::Point2d(-16, 5), b + cv::Point2d(16, 13), cv::Scalar(40, 100, 45), 5);  // a stem across b
  const cv::Point2d ar = a - cv::Point2d(kDisparity, 0.0);
  DrawFlower(right, ar, 17);
  cv::rectangle(right, cv::Rect(390, 190, 100, 100), cv::Scalar(40, 110, 50), cv::FILLED);  // a leaf over b
  const DetectionResult left_found = Detections(left.size(), {Detection(1, a), Detection(2, b)});
  const DetectionResult right_found = Detections(right.size(), {Detection(1, ar)});
  // Without dense refinement: the dense landing would resolve this tie too.
  auto make = [](bool tie_break) {
    const calibration::CameraModel camera = calibration::CameraModel::Ideal(640, 480, kFocalPx, 319.5, 239.5);
    auto stereo = RectifiedStereo::Create(camera, camera, Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-kBaselineMm, 0, 0)));
    LocatorOptions options;
    options.detector.species = Species::kChrysanthemum;
    options.refine_with_disparity = false;
    options.patch_tie_break = tie_break;
    auto locator = FlowerLocator::Create(*stereo, options);
    EXPECT_TRUE(locator.ok());
    return std::move(*locator);
  };
  const auto result = make(true).LocateBinocular(left, right, left_found, right_found);
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 2u);
  const LocatedFlower& first = result->flowers[0];
  ASSERT_EQ(first.status, LocateStatus::kLocated) << first.reason;
  EXPECT_EQ(first.match_method, MatchMethod::kPatchTie);
  EXPECT_EQ(first.right_id, 1);
  EXPECT_NEAR(first.disparity_px, kDisparity, 0.5);
  // The second's only candidate is taken: unmatched (not ambiguous), and guided matching finds
  // nothing under the leaf.
  EXPECT_EQ(result->flowers[1].status, LocateStatus::kUnmatched) << result->flowers[1].reason;
  EXPECT_EQ(result->matched, 1);

  const auto before = make(false).LocateBinocular(left, right, left_found, right_found);
  ASSERT_TRUE(before.ok());
  ASSERT_EQ(before->flowers.size(), 2u);
  EXPECT_EQ(before->flowers[0].status, LocateStatus::kAmbiguous);
  EXPECT_EQ(before->flowers[1].status, LocateStatus::kAmbiguous);
  EXPECT_EQ(before->matched, 0);

  // Look-alikes: both patches choose the one right stamen, so neither is taken (no guess).
  const auto alike = make(true).LocateBinocular(twins, right, left_found, right_found);
  ASSERT_TRUE(alike.ok());
  ASSERT_EQ(alike->flowers.size(), 2u);
  EXPECT_EQ(alike->flowers[0].status, LocateStatus::kAmbiguous);
  EXPECT_EQ(alike->flowers[1].status, LocateStatus::kAmbiguous);
  EXPECT_EQ(alike->matched, 0);
}

}  // namespace
}  // namespace anthesis::vision
