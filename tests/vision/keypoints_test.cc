#include "vision/keypoints.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/vision/synthetic_flowers.h"
#include "vision/flower_regions.h"
#include "vision/internal/rounding.h"

namespace anthesis::vision {
namespace {

using testing::DrawScene;
using testing::FillEllipse;
using testing::SyntheticFlower;

std::vector<cv::Point> OuterContour(const cv::Mat& mask) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  return contours.empty() ? std::vector<cv::Point>{} : contours[0];
}

TEST(FitPetalEllipse, RecoversADrawnEllipse) {
  cv::Mat mask = cv::Mat::zeros(120, 160, CV_8UC1);
  FillEllipse(mask, {80.25, 57.5}, 45.0, 25.0, 30.0, cv::Scalar(255));
  const auto fit = FitPetalEllipse(OuterContour(mask));
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_NEAR(fit->centre.x, 80.25, 0.3);
  EXPECT_NEAR(fit->centre.y, 57.5, 0.3);
  // The contour runs through the outermost pixel centres, half a pixel inside the true edge.
  EXPECT_NEAR(fit->semi_major_px, 45.0, 1.0);
  EXPECT_NEAR(fit->semi_minor_px, 25.0, 1.0);
  EXPECT_NEAR(fit->angle_deg, 30.0, 1.0);
  EXPECT_NEAR(TiltDeg(*fit), std::acos(25.0 / 45.0) * 180.0 / M_PI, 1.5);
}

TEST(FitPetalEllipse, ConvexHullIgnoresABiteInTheOutline) {
  cv::Mat mask = cv::Mat::zeros(120, 160, CV_8UC1);
  FillEllipse(mask, {80, 60}, 40.0, 40.0, 0.0, cv::Scalar(255));
  cv::rectangle(mask, cv::Rect(105, 50, 20, 20), cv::Scalar(0), cv::FILLED);  // an occluding leaf
  const auto hull = FitPetalEllipse(OuterContour(mask), EllipsePoints::kConvexHull);
  const auto contour = FitPetalEllipse(OuterContour(mask), EllipsePoints::kContour);
  ASSERT_TRUE(hull.ok());
  ASSERT_TRUE(contour.ok());
  EXPECT_LT(cv::norm(hull->centre - cv::Point2d(80, 60)), cv::norm(contour->centre - cv::Point2d(80, 60)));
}

TEST(FitPetalEllipse, RejectsTooFewPoints) {
  EXPECT_FALSE(FitPetalEllipse({{0, 0}, {1, 1}, {2, 0}}).ok());
}

TEST(Orientation, IsTheImageAngleOfTheArrowFromAToB) {
  EXPECT_NEAR(OrientationDeg({0, 0}, {10, 0}), 0.0, 1e-12);
  EXPECT_NEAR(OrientationDeg({0, 0}, {0, 10}), 90.0, 1e-12);  // +v is down: clockwise on screen
  EXPECT_NEAR(OrientationDeg({0, 0}, {-10, 0}), 180.0, 1e-12);
  EXPECT_NEAR(OrientationDeg({0, 0}, {0, -10}), 270.0, 1e-12);
  EXPECT_NEAR(OrientationDeg({5, 5}, {6, 6}), 45.0, 1e-12);
  EXPECT_TRUE(std::isnan(OrientationDeg({3, 3}, {3, 3})));
  EXPECT_NEAR(AngleDifferenceDeg(359.0, 2.0), 3.0, 1e-12);
  EXPECT_NEAR(AngleDifferenceDeg(10.0, 190.0), 180.0, 1e-12);
  EXPECT_NEAR(AngleDifferenceDeg(-30.0, 30.0), 60.0, 1e-12);
}

TEST(Tilt, FollowsTheAxisRatio) {
  EllipseFit e;
  e.semi_major_px = 40;
  e.semi_minor_px = 20;
  EXPECT_NEAR(TiltDeg(e), 60.0, 1e-9);
  e.semi_minor_px = 40;
  EXPECT_NEAR(TiltDeg(e), 0.0, 1e-9);
}

TEST(FindPistil, FindsAnOffsetDarkPistilAndTheOrientationFollows) {
  SyntheticFlower f;
  f.centre = {100, 80};
  f.semi_major = 40;
  f.semi_minor = 28;
  f.angle_deg = 20;
  f.pistil_offset = {-9, 6};  // A is left of and below B
  f.pistil_radius = 5;
  cv::Mat truth;
  const cv::Mat img = DrawScene({200, 160}, {f}, false, &truth);
  auto regions = ExtractFlowerRegions(truth, RegionOptions{});
  ASSERT_TRUE(regions.ok());
  ASSERT_EQ(regions->regions.size(), 1u);
  const auto& region = regions->regions[0];
  const auto pistil = FindPistil(img, RegionMask(*regions, region.label, region.bbox), region.bbox, PistilOptions{});
  ASSERT_TRUE(pistil.ok()) << pistil.error().message;
  ASSERT_TRUE(pistil->found);
  EXPECT_NEAR(pistil->point.x, 91.0, 0.5);
  EXPECT_NEAR(pistil->point.y, 86.0, 0.5);
  EXPECT_GT(pistil->circularity, 0.8);
  const auto ellipse = FitPetalEllipse(region.contour);
  ASSERT_TRUE(ellipse.ok());
  // Arrow A -> B points up and to the right: atan2(-6, 9) = -33.69 deg = 326.31 deg.
  EXPECT_NEAR(OrientationDeg(pistil->point, ellipse->centre), 360.0 - std::atan2(6.0, 9.0) * 180.0 / M_PI, 3.0);
  EXPECT_GT(EllipseRegionIoU(*ellipse, RegionMask(*regions, region.label, region.bbox), region.bbox), 0.95);
}

TEST(FindPistil, ReportsNotFoundOnAUniformFlower) {
  cv::Mat img(100, 100, CV_8UC3, testing::kLeafGreen());
  FillEllipse(img, {50, 50}, 30, 30, 0, testing::kPetalYellow());
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  FillEllipse(mask, {50, 50}, 30, 30, 0, cv::Scalar(255));
  const cv::Rect roi(19, 19, 63, 63);
  const auto pistil = FindPistil(img, mask(roi).clone(), roi, PistilOptions{});
  ASSERT_TRUE(pistil.ok());
  EXPECT_FALSE(pistil->found);
}

TEST(FindPistil, AStigmaMergedWithAShadowIsLocatedAtItsThickestPart) {
  // A dark stigma disc (r = 6 px at (45, 50)) with a thinner dark shadow streak attached on
  // its right: the blob's centroid lies in the streak, the stigma's centre does not.
  cv::Mat img(100, 100, CV_8UC3, testing::kLeafGreen());
  FillEllipse(img, {50, 50}, 34, 34, 0, testing::kPetalYellow());
  cv::rectangle(img, cv::Point(45, 47), cv::Point(72, 53), testing::kPistilDark(), cv::FILLED);
  FillEllipse(img, {45, 50}, 6, 6, 0, testing::kPistilDark());
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  FillEllipse(mask, {50, 50}, 34, 34, 0, cv::Scalar(255));
  const cv::Rect roi(15, 15, 71, 71);
  const auto pistil = FindPistil(img, mask(roi).clone(), roi, PistilOptions{});
  ASSERT_TRUE(pistil.ok());
  ASSERT_TRUE(pistil->found);
  EXPECT_NEAR(pistil->point.x, 45.0, 1.0);
  EXPECT_NEAR(pistil->point.y, 50.0, 1.0);
  // Without the inscribed-disc start A would be pulled into the streak.
  PistilOptions centroid_only;
  centroid_only.inscribed_below_circularity = 0.0;
  centroid_only.refine_circle = false;
  const auto plain = FindPistil(img, mask(roi).clone(), roi, centroid_only);
  ASSERT_TRUE(plain.ok() && plain->found);
  EXPECT_GT(plain->point.x, 49.0);
}

TEST(FindPistil, APriorAtTheRingCentreCutsTheStigmaFromAShadedPetal) {
  // A small dark stigma (r = 5 px at (50, 56)) joined by a dark streak to a larger shaded
  // petal patch (13 x 9 px at (50, 26)): the blob's thickest part is the patch. The petal ring's
  // centre B = (50, 54) and the arrow's reach (12 px) keep only the stigma end.
  cv::Mat img(100, 100, CV_8UC3, testing::kLeafGreen());
  FillEllipse(img, {50, 50}, 38, 38, 0, testing::kPetalYellow());
  FillEllipse(img, {50, 26}, 13, 9, 0, testing::kPistilDark());
  cv::rectangle(img, cv::Point(48, 26), cv::Point(52, 56), testing::kPistilDark(), cv::FILLED);
  FillEllipse(img, {50, 56}, 5, 5, 0, testing::kPistilDark());
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  FillEllipse(mask, {50, 50}, 38, 38, 0, cv::Scalar(255));
  const cv::Rect roi(11, 11, 79, 79);
  const auto whole = FindPistil(img, mask(roi).clone(), roi, PistilOptions{});
  ASSERT_TRUE(whole.ok() && whole->found);
  EXPECT_LT(whole->point.y, 40.0);  // without the prior: in the shaded patch
  const auto near = FindPistil(img, mask(roi).clone(), roi, PistilOptions{}, PistilPrior{{50.0, 54.0}, 12.0});
  ASSERT_TRUE(near.ok() && near->found);
  EXPECT_NEAR(near->point.x, 50.0, 1.5);
  EXPECT_NEAR(near->point.y, 56.0, 1.5);
  // A prior without a reach is bad input.
  EXPECT_FALSE(FindPistil(img, mask(roi).clone(), roi, PistilOptions{}, PistilPrior{{50.0, 54.0}, 0.0}).ok());
}

TEST(FindPistil, ARaggedBlobIsLocatedAtItsDarkestCore) {
  // Session 11: a dark stigma (r = 6 px at (42, 50)) merged with a larger, paler shaded patch
  // (graded, about 12 x 8 px round (60, 50), with an arm up its far side): the blob is ragged
  // (circularity ~0.3) and its largest inscribed disc lies in the shade. Its darkest quarter is
  // the stigma.
  cv::Mat img(100, 100, CV_8UC3, testing::kLeafGreen());
  FillEllipse(img, {50, 50}, 36, 36, 0, testing::kPetalYellow());
  for (int k = 0; k < 12; ++k) {
    FillEllipse(img, {66.0 - k, 50}, 12 - 0.5 * k, 8 - 0.3 * k, 0, cv::Scalar(36 + 0.3 * k, 170 - 1.5 * k, 205 - 2 * k));
  }
  cv::rectangle(img, cv::Point(66, 26), cv::Point(70, 50), cv::Scalar(36, 165, 200), cv::FILLED);
  FillEllipse(img, {42, 50}, 6, 6, 0, testing::kPistilDark());
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  FillEllipse(mask, {50, 50}, 36, 36, 0, cv::Scalar(255));
  const cv::Rect roi(13, 13, 75, 75);
  const auto whole = FindPistil(img, mask(roi).clone(), roi, PistilOptions{});  // core off by default
  ASSERT_TRUE(whole.ok() && whole->found);
  EXPECT_LT(whole->circularity, 0.5);
  EXPECT_GT(whole->point.x, 55.0);  // in the shade
  PistilOptions core;
  core.core_below_circularity = 0.5;
  const auto cored = FindPistil(img, mask(roi).clone(), roi, core);
  ASSERT_TRUE(cored.ok() && cored->found);
  EXPECT_NEAR(cored->point.x, 42.0, 1.0);
  EXPECT_NEAR(cored->point.y, 50.0, 1.0);
  // Only the point moves: the blob and its measures are the same.
  EXPECT_EQ(cored->area_px, whole->area_px);
  EXPECT_EQ(cored->circularity, whole->circularity);
  EXPECT_EQ(cored->score, whole->score);
  // A limit below the blob's circularity leaves it as it was.
  core.core_below_circularity = whole->circularity - 0.01;
  const auto below = FindPistil(img, mask(roi).clone(), roi, core);
  ASSERT_TRUE(below.ok() && below->found);
  EXPECT_EQ(below->point, whole->point);
}

TEST(FindPistilCandidates, AWiderClosenessAndStrongerContrastPreferADarkStigmaOffCentre) {
  // Session 11: a faint round fold at the flower's centroid and the dark stigma 0.6 radii off
  // it (a partly hidden flower's centroid is off its pistil). Paper C's score (closeness width
  // 0.18, contrast^1) takes the fold; width 0.5 and contrast^2 take the stigma.
  cv::Mat img(100, 100, CV_8UC3, testing::kLeafGreen());
  FillEllipse(img, {50, 50}, 36, 36, 0, testing::kPetalYellow());
  FillEllipse(img, {52, 50}, 3, 3, 0, cv::Scalar(35, 175, 205));
  FillEllipse(img, {50, 72}, 5, 5, 0, testing::kPistilDark());
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  FillEllipse(mask, {50, 50}, 36, 36, 0, cv::Scalar(255));
  const cv::Rect roi(13, 13, 75, 75);
  const auto paper = FindPistilCandidates(img, mask(roi).clone(), roi, PistilOptions{});
  ASSERT_TRUE(paper.ok());
  ASSERT_EQ(paper->size(), 2u);
  EXPECT_NEAR(paper->front().point.y, 50.0, 1.0);
  EXPECT_LT(paper->front().contrast, 0.5 * paper->back().contrast);
  PistilOptions wide;
  wide.closeness_width = 0.5;
  wide.contrast_power = 2.0;
  const auto untipped = FindPistilCandidates(img, mask(roi).clone(), roi, wide);
  ASSERT_TRUE(untipped.ok());
  ASSERT_EQ(untipped->size(), 2u);
  EXPECT_NEAR(untipped->front().point.x, 50.0, 1.0);
  EXPECT_NEAR(untipped->front().point.y, 72.0, 1.0);
  // The same blobs, only their order changed.
  EXPECT_EQ(untipped->back().point, paper->front().point);
}

TEST(FindPistil, RejectsBadInput) {
  cv::Mat img(50, 50, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::Mat mask(10, 10, CV_8UC1, cv::Scalar(255));
  EXPECT_FALSE(FindPistil(img, mask, cv::Rect(45, 45, 10, 10), PistilOptions{}).ok());  // outside
  EXPECT_FALSE(FindPistil(img, mask, cv::Rect(0, 0, 12, 10), PistilOptions{}).ok());    // size mismatch
  EXPECT_FALSE(FindPistil(cv::Mat(), mask, cv::Rect(0, 0, 10, 10), PistilOptions{}).ok());
  PistilOptions bad;
  bad.darker_by = std::nan("");
  EXPECT_FALSE(FindPistil(img, mask, cv::Rect(0, 0, 10, 10), bad).ok());
  for (auto set : {+[](PistilOptions& o) { o.closeness_width = 0.0; }, +[](PistilOptions& o) { o.contrast_power = 5.0; },
                   +[](PistilOptions& o) { o.core_below_circularity = 1.5; },
                   +[](PistilOptions& o) { o.core_quantile = 1.0; }, +[](PistilOptions& o) { o.core_quantile = 0.0; }}) {
    PistilOptions o;
    set(o);
    EXPECT_FALSE(FindPistil(img, mask, cv::Rect(0, 0, 10, 10), o).ok());
  }
}

}  // namespace
}  // namespace anthesis::vision

namespace anthesis::vision {
namespace {

TEST(EstimateOrientation, FusesTheArrowWithTheEllipseMinorAxis) {
  // A = (0, 0), B = (10, 1): the arrow says atan2(1, 10) = 5.711 deg with sigma
  // 0.7 / |AB| = 0.06965 rad = 3.991 deg. The ellipse's major axis is vertical (90 deg), so its
  // minor axis says 0 deg with sigma 0.35 / (40 - 30) = 0.035 rad = 2.005 deg.
  // Weighted mean: 5.711 * (1/3.991^2) / (1/3.991^2 + 1/2.005^2) = 1.149 deg.
  EllipseFit e;
  e.centre = {10, 1};
  e.semi_major_px = 40;
  e.semi_minor_px = 30;
  e.angle_deg = 90;
  OrientationOptions options;
  options.method = OrientationMethod::kFused;
  const auto fused = EstimateOrientation({0, 0}, e, options);
  EXPECT_NEAR(fused.orientation_deg, 1.149, 0.01);
  EXPECT_NEAR(fused.sigma_deg, 1.0 / std::sqrt(1 / (3.991 * 3.991) + 1 / (2.005 * 2.005)), 0.01);
  // The paper's arrow alone.
  options.method = OrientationMethod::kArrow;
  EXPECT_NEAR(EstimateOrientation({0, 0}, e, options).orientation_deg, 5.711, 0.001);
  // The minor axis is a line: it follows A -> B to the other side too.
  options.method = OrientationMethod::kFused;
  e.centre = {-10, -1};
  EXPECT_NEAR(EstimateOrientation({0, 0}, e, options).orientation_deg, 181.149, 0.01);
  // An axis far from the arrow (a bitten outline, not a tilted ring) is ignored.
  e.centre = {10, 1};
  e.angle_deg = 0;  // minor axis vertical: 84 deg from the arrow
  EXPECT_NEAR(EstimateOrientation({0, 0}, e, options).orientation_deg, 5.711, 0.001);
  options.axis_sigma_px = std::nan("");
  EXPECT_FALSE(options.Validate().ok());
}

// The stigma rays' inline rounding is std::lround on non-negative values: halves, the
// doubles next to them, integers, and random values up to the image sizes and beyond.
TEST(RoundNonNegative, IsLroundOfNonNegativeValues) {
  std::vector<double> values = {0.0, 0.5, 1.5, 2.5, 639.5, 1e9 + 0.5, 2147483646.5, 0.49999999999999994};
  for (int k = 0; k < 2000; ++k) {
    const double h = k + 0.5;
    values.push_back(h);
    values.push_back(std::nextafter(h, 0.0));
    values.push_back(std::nextafter(h, 1e300));
    values.push_back(static_cast<double>(k));
    values.push_back(std::nextafter(static_cast<double>(k), 1e300));
  }
  cv::RNG rng(3);
  for (int k = 0; k < 100000; ++k) values.push_back(rng.uniform(0.0, 5000.0));
  for (const double v : values) ASSERT_EQ(internal::RoundNonNegative(v), std::lround(v)) << v;
}

}  // namespace
}  // namespace anthesis::vision
