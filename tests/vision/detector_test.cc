#include "vision/detector.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <mutex>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/vision/synthetic_flowers.h"
#include "vision/internal/detection_steps.h"
#include "vision/internal/staged_jobs.h"
#include "vision/overlay.h"

namespace anthesis::vision {
namespace {

using testing::DrawScene;
using testing::SyntheticFlower;

std::vector<SyntheticFlower> Flowers() {
  SyntheticFlower a;
  a.centre = {90, 80};
  a.semi_major = 45;
  a.semi_minor = 30;
  a.angle_deg = 100;
  a.pistil_offset = {8, 0};  // A right of B: arrow A -> B points left, 180 deg
  a.pistil_radius = 5;
  SyntheticFlower b;
  b.centre = {240, 150};
  b.semi_major = 35;
  b.semi_minor = 25;
  b.angle_deg = 0;
  b.pistil_offset = {0, -7};  // A above B: arrow points down, 90 deg
  b.pistil_radius = 4;
  return {a, b};
}

class BothSpecies : public ::testing::TestWithParam<Species> {};

TEST_P(BothSpecies, FindsEachFlowerWithItsPistilOrientationAndTilt) {
  const Species species = GetParam();
  const cv::Mat img = DrawScene({320, 240}, Flowers(), species == Species::kChrysanthemum);
  DetectorOptions options;
  options.species = species;
  const auto result = DetectFlowers(img, options);
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->flowers.size(), 2u);
  const auto& a = result->flowers[0];  // larger first
  const auto& b = result->flowers[1];
  EXPECT_EQ(a.id, 1);
  EXPECT_EQ(b.id, 2);
  EXPECT_TRUE(a.pistil_found);
  EXPECT_TRUE(b.pistil_found);
  EXPECT_NEAR(a.pistil.x, 98.0, 0.7);
  EXPECT_NEAR(a.pistil.y, 80.0, 0.7);
  EXPECT_NEAR(b.pistil.x, 240.0, 0.7);
  EXPECT_NEAR(b.pistil.y, 143.0, 0.7);
  // Paper C's arrow A -> ellipse centre is exactly what was drawn.
  EXPECT_LT(AngleDifferenceDeg(a.paper_orientation_deg, 180.0), 3.0);
  EXPECT_LT(AngleDifferenceDeg(b.paper_orientation_deg, 90.0), 3.0);
  // b is drawn like a tilted flower (minor axis along A -> B): the fused estimate agrees.
  ASSERT_TRUE(b.growth.valid);
  EXPECT_LT(AngleDifferenceDeg(b.orientation_deg, 90.0), 3.0);
  EXPECT_LT(std::abs(std::remainder(b.growth.axis_deg - 90.0, 180.0)), 2.0);
  // a is not (minor axis at 10 deg, arrow at 180 deg): the fused estimate lies between the two.
  EXPECT_LT(AngleDifferenceDeg(a.orientation_deg, 185.0), 5.5);
  EXPECT_NEAR(a.ellipse.centre.x, 90.0, 0.7);
  EXPECT_NEAR(a.ellipse.semi_major_px, 45.0, 1.5);
  EXPECT_NEAR(a.tilt_deg, std::acos(30.0 / 45.0) * 180 / M_PI, 2.5);
  EXPECT_GT(a.score, 0.7);
  EXPECT_LE(a.score, 1.0);
  EXPECT_TRUE(a.bbox.contains({90, 80}));
  EXPECT_NEAR(a.area_px, M_PI * 45 * 30, 150);
  EXPECT_FALSE(a.contour.empty());
  if (species == Species::kChrysanthemum) {
    ASSERT_TRUE(a.stamen_centroid.has_value());
    EXPECT_NEAR(a.stamen_centroid->x, 98.0, 0.7);
    EXPECT_FALSE(result->stamen_mask.empty());
  } else {
    EXPECT_FALSE(a.stamen_centroid.has_value());
  }
  EXPECT_EQ(result->mask.size(), img.size());
  EXPECT_GT(result->total_ms, 0.0);
  bool has_keypoints = false;
  for (const auto& t : result->timings) has_keypoints = has_keypoints || t.stage == "keypoints";
  EXPECT_TRUE(has_keypoints);
}

INSTANTIATE_TEST_SUITE_P(Species, BothSpecies, ::testing::Values(Species::kCantaloupe, Species::kChrysanthemum));

TEST(DetectFlowers, BadInputsAreErrors) {
  DetectorOptions options;
  EXPECT_FALSE(DetectFlowers(cv::Mat(), options).ok());
  EXPECT_FALSE(DetectFlowers(cv::Mat(100, 100, CV_16UC3, cv::Scalar(1)), options).ok());
  EXPECT_FALSE(DetectFlowers(cv::Mat(10, 200, CV_8UC3, cv::Scalar(1, 2, 3)), options).ok());
  EXPECT_FALSE(DetectFlowers(cv::Mat(100, 100, CV_8UC3, cv::Scalar(255, 255, 255)), options).ok());
  EXPECT_FALSE(DetectFlowers(cv::Mat(100, 100, CV_8UC3, cv::Scalar(0, 0, 0)), options).ok());
  options.pistil.window_fraction = std::nan("");
  const cv::Mat img = DrawScene({320, 240}, Flowers(), false);
  const auto bad = DetectFlowers(img, options);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

TEST(DetectFlowers, AFlowerlessImageHasNoDetections) {
  const cv::Mat img = DrawScene({160, 120}, {}, false);
  const auto result = DetectFlowers(img, DetectorOptions{});
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_TRUE(result->flowers.empty());
}

TEST(Overlay, DrawsEachLayerOnlyWhenAskedFor) {
  const cv::Mat img = DrawScene({320, 240}, Flowers(), false);
  const auto result = DetectFlowers(img, DetectorOptions{});
  ASSERT_TRUE(result.ok());
  OverlayOptions none;
  none.mask_tint = none.stamen_tint = none.contours = none.ellipses = none.pistils = none.arrows =
      none.stamen_centroids = none.labels = false;
  const auto blank = RenderOverlay(img, *result, none);
  ASSERT_TRUE(blank.ok());
  EXPECT_EQ(cv::norm(*blank, img, cv::NORM_INF), 0.0);
  const auto full = RenderOverlay(img, *result);
  ASSERT_TRUE(full.ok());
  EXPECT_GT(cv::norm(*full, img, cv::NORM_L1), 1000.0);
  // Only the tint: every changed pixel lies on the flower mask.
  OverlayOptions tint = none;
  tint.mask_tint = true;
  const auto tinted = RenderOverlay(img, *result, tint);
  cv::Mat diff;
  cv::absdiff(*tinted, img, diff);
  cv::Mat diff_grey;
  cv::cvtColor(diff, diff_grey, cv::COLOR_BGR2GRAY);
  const cv::Mat changed = diff_grey > 0;
  EXPECT_GT(cv::countNonZero(changed), 0);
  EXPECT_EQ(cv::countNonZero(changed & (result->mask == 0)), 0);
  // The pistil layer puts a red dot on A.
  OverlayOptions pistils = none;
  pistils.pistils = true;
  const auto dotted = RenderOverlay(img, *result, pistils);
  const cv::Point a(static_cast<int>(std::lround(result->flowers[0].pistil.x)),
                    static_cast<int>(std::lround(result->flowers[0].pistil.y)));
  EXPECT_EQ(dotted->at<cv::Vec3b>(a), cv::Vec3b(0, 0, 255));
  OverlayOptions bad;
  bad.tint_alpha = 2.0;
  EXPECT_FALSE(RenderOverlay(img, *result, bad).ok());
  cv::Mat wrong_size(10, 10, CV_8UC3);
  EXPECT_FALSE(DrawDetections(wrong_size, *result, OverlayOptions{}).ok());
}

}  // namespace
}  // namespace anthesis::vision

namespace anthesis::vision {
namespace {

class TouchingFlowers : public ::testing::TestWithParam<Species> {};

TEST_P(TouchingFlowers, AreSplitIntoOneDetectionEach) {
  const Species species = GetParam();
  SyntheticFlower a;
  a.centre = {110, 100};
  a.semi_major = 40;
  a.semi_minor = 34;
  a.pistil_offset = {-4, 2};
  a.pistil_radius = 5;
  SyntheticFlower b = a;
  b.centre = {178, 110};  // overlaps a by ~12 px
  b.pistil_offset = {3, -3};
  const cv::Mat img = DrawScene({300, 220}, {a, b}, species == Species::kChrysanthemum);
  DetectorOptions options;
  options.species = species;
  options.split.enabled = false;
  const auto fused = DetectFlowers(img, options);
  ASSERT_TRUE(fused.ok());
  EXPECT_EQ(fused->flowers.size(), 1u) << "the two flowers form one region";
  options.split.enabled = true;
  const auto split = DetectFlowers(img, options);
  ASSERT_TRUE(split.ok()) << split.error().message;
  ASSERT_EQ(split->flowers.size(), 2u);
  std::vector<cv::Point2d> pistils = {split->flowers[0].pistil, split->flowers[1].pistil};
  std::sort(pistils.begin(), pistils.end(), [](auto& p, auto& q) { return p.x < q.x; });
  EXPECT_NEAR(pistils[0].x, 106.0, 1.0);
  EXPECT_NEAR(pistils[0].y, 102.0, 1.0);
  EXPECT_NEAR(pistils[1].x, 181.0, 1.0);
  EXPECT_NEAR(pistils[1].y, 107.0, 1.0);
  for (const auto& f : split->flowers) {
    EXPECT_GT(f.area_px, 3000);
    EXPECT_TRUE(f.pistil_found);
  }
}

TEST(TouchingFlowers, AreSplitByTheirShapeWhenOnlyOnePistilIsSeen) {
  SyntheticFlower a;
  a.centre = {100, 100};
  a.semi_major = 40;
  a.semi_minor = 36;
  a.pistil_offset = {-3, 2};
  a.pistil_radius = 5;
  SyntheticFlower b = a;
  b.centre = {176, 104};  // touches a over a short neck
  b.pistil_radius = 0;    // its pistil is not visible (shade, a fold)
  const cv::Mat img = DrawScene({300, 220}, {a, b}, false);
  DetectorOptions options;
  options.split.distance_peaks = false;
  const auto pistils_only = DetectFlowers(img, options);
  ASSERT_TRUE(pistils_only.ok());
  EXPECT_EQ(pistils_only->flowers.size(), 1u) << "one pistil seed cannot split the region";
  options.split.distance_peaks = true;
  const auto split = DetectFlowers(img, options);
  ASSERT_TRUE(split.ok()) << split.error().message;
  ASSERT_EQ(split->flowers.size(), 2u);
  std::vector<cv::Point2d> centres = {split->flowers[0].ellipse.centre, split->flowers[1].ellipse.centre};
  std::sort(centres.begin(), centres.end(), [](auto& p, auto& q) { return p.x < q.x; });
  EXPECT_NEAR(centres[0].x, 100.0, 3.0);
  EXPECT_NEAR(centres[1].x, 176.0, 3.0);
  for (const auto& f : split->flowers) EXPECT_GT(f.area_px, 3500);
  options.split.peaks.min_rise_fraction = 1.5;
  EXPECT_FALSE(DetectFlowers(img, options).ok());
}

// A small chrysanthemum overlapping a large one: both white, no neck between them. Each
// stamen disc seeds its flower and its size sets the flower's share of the fused region.
TEST(TouchingFlowers, ASmallChrysanthemumOnALargeOneKeepsItsOwnPetals) {
  SyntheticFlower large;
  large.centre = {110, 110};
  large.semi_major = 56;
  large.semi_minor = 52;
  large.pistil_offset = {0, 0};
  large.pistil_radius = 14;
  SyntheticFlower small = large;
  small.centre = {186, 120};  // overlaps the large flower by ~8 px
  small.semi_major = 24;
  small.semi_minor = 22;
  small.pistil_radius = 6;
  const cv::Mat img = DrawScene({260, 230}, {large, small}, true);
  DetectorOptions options;
  options.species = Species::kChrysanthemum;
  const auto split = DetectFlowers(img, options);
  ASSERT_TRUE(split.ok()) << split.error().message;
  ASSERT_EQ(split->flowers.size(), 2u);
  const FlowerDetection& l = split->flowers[0];  // by decreasing area
  const FlowerDetection& s = split->flowers[1];
  ASSERT_TRUE(l.stamen_centroid && s.stamen_centroid);
  EXPECT_LT(cv::norm(*l.stamen_centroid - large.centre), 1.0);
  EXPECT_LT(cv::norm(*s.stamen_centroid - small.centre), 1.0);
  const double small_area = 3.14159265358979 * small.semi_major * small.semi_minor;
  EXPECT_GT(s.area_px, 0.8 * small_area);
  EXPECT_LT(s.area_px, 1.1 * small_area);
  EXPECT_LT(cv::norm(s.ellipse.centre - small.centre), 4.0);
  // The distance-transform watershed lets the large flower flood into the small one.
  options.split.sized_stamen_flood = false;
  const auto watershed = DetectFlowers(img, options);
  ASSERT_TRUE(watershed.ok());
  ASSERT_EQ(watershed->flowers.size(), 2u);
  EXPECT_LT(watershed->flowers[1].area_px, s.area_px);
}

INSTANTIATE_TEST_SUITE_P(Species, TouchingFlowers, ::testing::Values(Species::kCantaloupe, Species::kChrysanthemum));

}  // namespace
}  // namespace anthesis::vision

namespace anthesis::vision {
namespace {

// Session 8, cantaloupe: a small flower in front of a larger one, no neck between them. The
// large flower's pistil sits deepest in the fused region, so the distance-transform watershed
// floods part of the small flower from it; the geodesic flood over each pistil's depth in the
// region keeps the small flower's petals with its own pistil.
TEST(TouchingFlowers, ASmallCantaloupeInFrontOfALargeOneKeepsItsOwnPetals) {
  SyntheticFlower large;
  large.centre = {110, 110};
  large.semi_major = 46;
  large.semi_minor = 43;
  large.pistil_offset = {-3, 2};
  large.pistil_radius = 6;
  SyntheticFlower small;
  small.centre = {170, 112};
  small.semi_major = 30;
  small.semi_minor = 28;
  small.pistil_offset = {2, 0};
  small.pistil_radius = 4;
  const cv::Mat img = DrawScene({240, 220}, {large, small}, false);  // the small one drawn last
  cv::Mat small_mask = cv::Mat::zeros(img.size(), CV_8UC1);
  testing::FillEllipse(small_mask, small.centre, small.semi_major, small.semi_minor, 0, cv::Scalar(255));
  const int small_area = cv::countNonZero(small_mask);
  DetectorOptions options;
  const auto split = DetectFlowers(img, options);
  ASSERT_TRUE(split.ok()) << split.error().message;
  ASSERT_EQ(split->flowers.size(), 2u);
  const FlowerDetection& l = split->flowers[0];  // by decreasing area
  const FlowerDetection& s = split->flowers[1];
  EXPECT_LT(cv::norm(l.pistil - (large.centre + large.pistil_offset)), 1.0);
  EXPECT_LT(cv::norm(s.pistil - (small.centre + small.pistil_offset)), 1.0);
  EXPECT_GT(s.area_px, 0.92 * small_area);
  EXPECT_LT(s.area_px, 1.05 * small_area);
  // The distance-transform watershed (sessions 1-7) gives part of the small flower to the large.
  options.split.sized_pistil_flood = false;
  const auto watershed = DetectFlowers(img, options);
  ASSERT_TRUE(watershed.ok());
  ASSERT_EQ(watershed->flowers.size(), 2u);
  EXPECT_LT(watershed->flowers[1].area_px, 0.88 * small_area);
}

// Session 8, cantaloupe: the pistil of the flower behind merged with a dark shadow into a blob
// that is not round, so it is no seed by the round-pistil rule; as a loose seed it splits the
// region, and the split is kept because both parts fit their ellipses better than the whole.
TEST(TouchingFlowers, ALooseSeedSplitsWhenThePartsAreFlowerShaped) {
  SyntheticFlower behind;
  behind.centre = {172, 112};
  behind.semi_major = 32;
  behind.semi_minor = 30;
  behind.pistil_offset = {4, 0};
  behind.pistil_radius = 4;
  SyntheticFlower front;
  front.centre = {110, 110};
  front.semi_major = 46;
  front.semi_minor = 43;
  front.pistil_offset = {-3, 2};
  front.pistil_radius = 6;
  cv::Mat img = DrawScene({240, 220}, {behind, front}, false);
  // A shadow streak joined to the rear pistil: one dark blob, circularity well below 0.7.
  cv::ellipse(img, cv::Point(184, 116), cv::Size(12, 2), 30, 0, 360, testing::kPistilDark(), cv::FILLED);
  DetectorOptions options;
  options.split.loose_pistil_seeds = false;
  options.split.distance_peaks = false;
  const auto strict = DetectFlowers(img, options);
  ASSERT_TRUE(strict.ok());
  EXPECT_EQ(strict->flowers.size(), 1u) << "one round pistil cannot split the region";
  options.split.loose_pistil_seeds = true;
  const auto loose = DetectFlowers(img, options);
  ASSERT_TRUE(loose.ok()) << loose.error().message;
  ASSERT_EQ(loose->flowers.size(), 2u);
  EXPECT_LT(cv::norm(loose->flowers[0].pistil - (front.centre + front.pistil_offset)), 1.5);
  EXPECT_LT(cv::norm(loose->flowers[1].ellipse.centre - behind.centre), 6.0);
  // The parts must fit better than the whole: demanding a gain no split reaches keeps it whole.
  options.split.loose_min_iou_gain = 0.5;
  const auto demanding = DetectFlowers(img, options);
  ASSERT_TRUE(demanding.ok());
  EXPECT_EQ(demanding->flowers.size(), 1u);
}

// Zero-mean Gaussian noise of `sigma` grey levels on every channel, saturated to 8 bits.
void AddGaussianNoise(cv::Mat& img, uint64_t seed, double sigma) {
  cv::Mat noise(img.size(), CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
  cv::Mat img16;
  img.convertTo(img16, CV_16SC3);
  img16 += noise;
  img16.convertTo(img, CV_8UC3);
}

// Session 9, cantaloupe: a pale flower behind a saturated one, its pistil hidden and no neck
// between them (no pistil seed, no distance peak, no loose seed): only the petal colours tell
// them apart, and the colour split cuts the region along the colour boundary.
cv::Mat PaleBehindSaturated(const SyntheticFlower& behind, const SyntheticFlower& front) {
  cv::Mat img(220, 240, CV_8UC3, testing::kLeafGreen());
  const cv::Scalar pale(110, 212, 235);  // HSV saturation ~0.53 (the renderer's pale flowers: 0.45-0.62)
  testing::FillEllipse(img, behind.centre, behind.semi_major, behind.semi_minor, 0, pale);
  testing::FillEllipse(img, front.centre, front.semi_major, front.semi_minor, 0, testing::kPetalYellow());
  testing::FillEllipse(img, front.centre + front.pistil_offset, front.pistil_radius, front.pistil_radius, 0,
                       testing::kPistilDark());
  AddGaussianNoise(img, 11, 5.0);
  return img;
}

// The pair both colour-split tests use: a pale flower partly behind a saturated one.
std::pair<SyntheticFlower, SyntheticFlower> PaleAndSaturatedPair() {
  SyntheticFlower behind;
  behind.centre = {160, 110};
  behind.semi_major = 40;
  behind.semi_minor = 38;
  SyntheticFlower front;
  front.centre = {100, 110};
  front.semi_major = 44;
  front.semi_minor = 42;
  return {behind, front};
}

// The two flowers' union as a region mask (255 inside), as segmentation would give it.
cv::Mat PairMask(const SyntheticFlower& behind, const SyntheticFlower& front, cv::Size size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  testing::FillEllipse(mask, behind.centre, behind.semi_major, behind.semi_minor, 0, cv::Scalar(255));
  testing::FillEllipse(mask, front.centre, front.semi_major, front.semi_minor, 0, cv::Scalar(255));
  return mask;
}

TEST(TouchingFlowers, APaleFlowerBesideASaturatedOneIsSplitAlongTheColourBoundary) {
  auto [behind, front] = PaleAndSaturatedPair();
  front.pistil_offset = {-2, 1};
  front.pistil_radius = 6;
  const cv::Mat img = PaleBehindSaturated(behind, front);
  DetectorOptions options;
  options.split.colour_drop_pistilless = false;  // the pale flower's pistil is hidden (see below)
  options.split.colour_split = false;
  const auto without = DetectFlowers(img, options);
  ASSERT_TRUE(without.ok()) << without.error().message;
  ASSERT_EQ(without->flowers.size(), 1u) << "no seed splits the region without the colours";
  options.split.colour_split = true;
  const auto with = DetectFlowers(img, options);
  ASSERT_TRUE(with.ok()) << with.error().message;
  ASSERT_EQ(with->flowers.size(), 2u);
  // The larger part is the front flower with its pistil; the pale one keeps its own outline.
  EXPECT_LT(cv::norm(with->flowers[0].pistil - (front.centre + front.pistil_offset)), 1.5);
  EXPECT_LT(cv::norm(with->flowers[1].ellipse.centre - behind.centre), 8.0);  // a crescent's fit
  // The cut follows the colours: the pale part is the pale flower's visible crescent.
  cv::Mat pale_truth = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::Mat front_truth = cv::Mat::zeros(img.size(), CV_8UC1);
  testing::FillEllipse(pale_truth, behind.centre, behind.semi_major, behind.semi_minor, 0, cv::Scalar(255));
  testing::FillEllipse(front_truth, front.centre, front.semi_major, front.semi_minor, 0, cv::Scalar(255));
  pale_truth &= ~front_truth;
  cv::Mat pale_part = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::drawContours(pale_part, std::vector<std::vector<cv::Point>>{with->flowers[1].contour}, 0, cv::Scalar(255),
                   cv::FILLED);
  const double iou = cv::countNonZero(pale_part & pale_truth) / double(cv::countNonZero(pale_part | pale_truth));
  EXPECT_GT(iou, 0.85) << "the pale part is not the pale flower's crescent";
  EXPECT_LT(cv::countNonZero(pale_part & front_truth), 0.05 * cv::countNonZero(pale_truth));
  // Session 10 (the default): a part with no pistil candidate is dropped; the front flower
  // keeps its own outline, without the pale crescent.
  options.split.colour_drop_pistilless = true;
  const auto dropped = DetectFlowers(img, options);
  ASSERT_TRUE(dropped.ok());
  ASSERT_EQ(dropped->flowers.size(), 1u);
  EXPECT_LT(cv::norm(dropped->flowers[0].pistil - (front.centre + front.pistil_offset)), 1.5);
  cv::Mat front_part = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::drawContours(front_part, std::vector<std::vector<cv::Point>>{dropped->flowers[0].contour}, 0,
                   cv::Scalar(255), cv::FILLED);
  EXPECT_LT(cv::countNonZero(front_part & pale_truth), 0.05 * cv::countNonZero(pale_truth));
  // Demanding a gain of fit no split reaches keeps the region whole.
  options.split.colour_drop_pistilless = false;
  options.split.colour_min_iou_gain = 0.5;
  const auto demanding = DetectFlowers(img, options);
  ASSERT_TRUE(demanding.ok());
  EXPECT_EQ(demanding->flowers.size(), 1u);
}

TEST(SplitByColour, OneColourOrARingAroundADeeperCentreIsNotSplit) {
  const auto [behind, front] = PaleAndSaturatedPair();
  const cv::Mat two = PaleBehindSaturated(behind, front);
  const cv::Mat mask = PairMask(behind, front, two.size());
  const cv::Rect roi = cv::boundingRect(mask);
  ColourSplitOptions options;
  const ColourSplit split = SplitByColour(two, mask(roi).clone(), roi, options);
  ASSERT_EQ(split.parts.size(), 2u);
  EXPECT_GT(split.separation, options.min_separation);
  // One colour: the same region in the saturated yellow alone has no two clusters.
  cv::Mat one = two.clone();
  one.setTo(testing::kPetalYellow(), mask);
  AddGaussianNoise(one, 5, 5.0);
  const ColourSplit single = SplitByColour(one, mask(roi).clone(), roi, options);
  EXPECT_TRUE(single.parts.empty());
  EXPECT_LT(single.separation, options.min_separation);
  // A pale flower with a saturated centre: two clusters, but one encloses the other.
  cv::Mat ring = two.clone();
  cv::Mat flower = cv::Mat::zeros(two.size(), CV_8UC1);
  testing::FillEllipse(flower, front.centre, front.semi_major, front.semi_minor, 0, cv::Scalar(255));
  ring.setTo(cv::Scalar(110, 212, 235), flower);
  testing::FillEllipse(ring, front.centre, 22, 21, 0, testing::kPetalYellow());
  const cv::Rect box = cv::boundingRect(flower);
  const ColourSplit nested = SplitByColour(ring, flower(box).clone(), box, options);
  EXPECT_GT(nested.separation, options.min_separation) << "the ring and the centre differ in colour";
  EXPECT_TRUE(nested.parts.empty()) << "but a ring around a centre is one flower";
  options.max_nested = 1.0;
  EXPECT_EQ(SplitByColour(ring, flower(box).clone(), box, options).parts.size(), 2u);
}

// Session 10: the pretest on every pretest_stride-th sample ends a one-colour region early
// and leaves a two-colour one to the whole clustering, which gives the same parts as without it.
TEST(SplitByColour, ThePretestOnASubsampleEndsOnlyUnseparatedRegions) {
  const auto [behind, front] = PaleAndSaturatedPair();
  const cv::Mat two = PaleBehindSaturated(behind, front);
  const cv::Mat mask = PairMask(behind, front, two.size());
  const cv::Rect roi = cv::boundingRect(mask);
  ColourSplitOptions pretest;  // stride 4
  ColourSplitOptions whole;
  whole.pretest_stride = 1;
  ASSERT_GT(pretest.pretest_stride, 1);
  const ColourSplit a = SplitByColour(two, mask(roi).clone(), roi, pretest);
  const ColourSplit b = SplitByColour(two, mask(roi).clone(), roi, whole);
  ASSERT_EQ(a.parts.size(), 2u);
  ASSERT_EQ(b.parts.size(), 2u);
  EXPECT_EQ(a.separation, b.separation);
  for (size_t i = 0; i < 2; ++i) EXPECT_EQ(cv::countNonZero(a.parts[i] != b.parts[i]), 0);
  // One colour: the subsample's separation ends it, below pretest_share x min_separation.
  cv::Mat one = two.clone();
  one.setTo(testing::kPetalYellow(), mask);
  AddGaussianNoise(one, 5, 5.0);
  const ColourSplit early = SplitByColour(one, mask(roi).clone(), roi, pretest);
  EXPECT_TRUE(early.parts.empty());
  EXPECT_GT(early.separation, 0.0);
  EXPECT_LT(early.separation, pretest.pretest_share * pretest.min_separation);
  const ColourSplit full = SplitByColour(one, mask(roi).clone(), roi, whole);
  EXPECT_TRUE(full.parts.empty());
  EXPECT_NE(full.separation, early.separation) << "the whole clustering ran";
  // A pretest share of 0 lets every region through to the whole clustering.
  pretest.pretest_share = 0.0;
  EXPECT_EQ(SplitByColour(one, mask(roi).clone(), roi, pretest).separation, full.separation);
  whole.pretest_stride = 0;
  EXPECT_FALSE(whole.Validate().ok());
  whole.pretest_stride = 4;
  whole.pretest_share = 1.5;
  EXPECT_FALSE(whole.Validate().ok());
}

// Session 11: without the petal-tip prior (here petal_tips = 0) the stigma-sphere search runs
// only when asked for (untipped_stigma_sphere). A half-lit stigma sphere (r = 7 px at (82, 80))
// above its soft cast shadow: the dark blob takes A into the shadow; the sphere's outline is
// centred on the sphere. (This crisp synthetic shadow scores close to the sphere, so the gain
// asked is 1.05 here, 3 by default.)
TEST(DetectFlowers, WithoutThePetalTipsTheSphereSearchRunsOnlyWhenAskedFor) {
  cv::Mat img(160, 160, CV_8UC3, testing::kLeafGreen());
  testing::FillEllipse(img, {80, 80}, 36, 30, 0, testing::kPetalYellow());
  cv::Mat shadow = img.clone();
  testing::FillEllipse(shadow, {82, 88}, 13, 5, 0, cv::Scalar(35, 150, 175));
  cv::GaussianBlur(shadow, img, cv::Size(), 1.5);
  cv::Mat sphere = cv::Mat::zeros(img.size(), CV_8UC1);
  testing::FillEllipse(sphere, {82, 80}, 7, 7, 0, cv::Scalar(255));
  const cv::Scalar lit(150, 235, 250);
  const cv::Scalar dark = testing::kPistilDark();
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      if (sphere.at<uint8_t>(y, x) == 0) continue;
      const cv::Scalar& c = y < 80 ? lit : dark;
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]),
                                          static_cast<uint8_t>(c[2]));
    }
  }
  DetectorOptions options;
  options.petal_tips = 0;
  options.stigma_sphere.min_gain = 1.05;
  const auto plain = DetectFlowers(img, options);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_EQ(plain->flowers.size(), 1u);
  ASSERT_TRUE(plain->flowers[0].pistil_found);
  EXPECT_FALSE(plain->flowers[0].centre_from_tips);
  EXPECT_GT(plain->flowers[0].pistil.y, 84.0);  // in the shadow
  options.untipped_stigma_sphere = true;
  const auto searched = DetectFlowers(img, options);
  ASSERT_TRUE(searched.ok());
  ASSERT_EQ(searched->flowers.size(), 1u);
  EXPECT_NEAR(searched->flowers[0].pistil.x, 82.0, 1.0);
  EXPECT_NEAR(searched->flowers[0].pistil.y, 80.0, 1.0);
}

TEST(DetectorOptions, NewSplitAndStigmaSphereLimitsAreChecked) {
  DetectorOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.split.max_split_depth = 0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.loose_seed_circularity = 1.5;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.loose_seed_offset_fraction = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.loose_min_iou_gain = std::nan("");
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.stigma_sphere_below_circularity = -1.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.stigma_sphere.min_gain = -1.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.colour.min_share = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.colour.min_value = 300;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.colour_max_ellipse_iou = 1.5;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.split.colour_min_iou_gain = std::nan("");
  EXPECT_FALSE(options.Validate().ok());
  // Session 11.
  options = {};
  options.untipped_pistil_closeness_width = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.untipped_pistil_contrast_power = -1.0;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.pistil_core_below_circularity = std::nan("");
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.pistil.core_quantile = 0.0;
  EXPECT_FALSE(options.Validate().ok());
}

// Bit for bit, NaN equal to NaN.
bool Same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

void ExpectSameDetections(const DetectionResult& got, const DetectionResult& expected, const std::string& what) {
  ASSERT_EQ(got.flowers.size(), expected.flowers.size()) << what;
  EXPECT_EQ(cv::countNonZero(got.mask != expected.mask), 0) << what;
  EXPECT_EQ(got.stamen_mask.empty(), expected.stamen_mask.empty()) << what;
  if (!got.stamen_mask.empty()) {
    EXPECT_EQ(cv::countNonZero(got.stamen_mask != expected.stamen_mask), 0) << what;
  }
  ASSERT_EQ(got.timings.size(), expected.timings.size()) << what;
  for (size_t i = 0; i < got.timings.size(); ++i) EXPECT_EQ(got.timings[i].stage, expected.timings[i].stage) << what;
  for (size_t i = 0; i < got.flowers.size(); ++i) {
    const FlowerDetection& a = got.flowers[i];
    const FlowerDetection& b = expected.flowers[i];
    const std::string at = what + ", flower " + std::to_string(i);
    EXPECT_EQ(a.id, b.id) << at;
    EXPECT_EQ(a.bbox, b.bbox) << at;
    EXPECT_EQ(a.area_px, b.area_px) << at;
    EXPECT_EQ(a.pistil, b.pistil) << at;
    EXPECT_EQ(a.pistil_found, b.pistil_found) << at;
    EXPECT_EQ(a.ellipse.centre, b.ellipse.centre) << at;
    EXPECT_TRUE(Same(a.ellipse.semi_major_px, b.ellipse.semi_major_px) && Same(a.ellipse.semi_minor_px, b.ellipse.semi_minor_px) &&
                Same(a.ellipse.angle_deg, b.ellipse.angle_deg))
        << at;
    EXPECT_EQ(a.centre, b.centre) << at;
    EXPECT_EQ(a.centre_from_tips, b.centre_from_tips) << at;
    EXPECT_TRUE(Same(a.orientation_deg, b.orientation_deg) && Same(a.orientation_sigma_deg, b.orientation_sigma_deg) &&
                Same(a.paper_orientation_deg, b.paper_orientation_deg) && Same(a.tilt_deg, b.tilt_deg) &&
                Same(a.score, b.score))
        << at;
    EXPECT_EQ(a.growth.valid, b.growth.valid) << at;
    EXPECT_TRUE(Same(a.growth.orientation_deg, b.growth.orientation_deg) && Same(a.growth.tilt_deg, b.growth.tilt_deg)) << at;
    EXPECT_EQ(a.contour, b.contour) << at;
    EXPECT_EQ(a.stamen_centroid.has_value(), b.stamen_centroid.has_value()) << at;
    if (a.stamen_centroid && b.stamen_centroid) {
      EXPECT_EQ(*a.stamen_centroid, *b.stamen_centroid) << at;
    }
    EXPECT_EQ(a.stamen_area_px, b.stamen_area_px) << at;
    EXPECT_EQ(a.stamen_bbox, b.stamen_bbox) << at;
  }
}

// Frames with lone, touching (split) and overlapping flowers of random sizes.
cv::Mat RandomScene(cv::RNG& rng, bool chrysanthemum) {
  std::vector<SyntheticFlower> flowers;
  const int n = rng.uniform(2, 7);
  for (int k = 0; k < n; ++k) {
    SyntheticFlower f;
    f.centre = {rng.uniform(30.0, 290.0), rng.uniform(30.0, 210.0)};
    f.semi_major = rng.uniform(18.0, 45.0);
    f.semi_minor = f.semi_major * rng.uniform(0.6, 1.0);
    f.angle_deg = rng.uniform(0.0, 180.0);
    f.pistil_offset = {rng.uniform(-6.0, 6.0), rng.uniform(-6.0, 6.0)};
    f.pistil_radius = rng.uniform(3.0, 6.0);
    flowers.push_back(f);
    if (k == 0) {  // a touching neighbour
      SyntheticFlower g = f;
      g.centre.x += 1.6 * f.semi_major;
      flowers.push_back(g);
    }
  }
  return DrawScene({320, 240}, flowers, chrysanthemum, nullptr, static_cast<unsigned>(rng.uniform(1, 1000)));
}

// DetectFlowersOnCores is DetectFlowers for every frame, whatever the frames, the threads and
// the work beside them; each side step runs once.
TEST(DetectFlowersOnCores, GivesEachFrameDetectFlowersOwnResult) {
  cv::RNG rng(41);
  size_t flowers_seen = 0;
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<cv::Mat> images;
    std::vector<DetectorOptions> options(3);
    for (int f = 0; f < 3; ++f) {
      const bool chrysanthemum = (trial + f) % 2 == 1;
      images.push_back(RandomScene(rng, chrysanthemum));
      options[f].species = chrysanthemum ? Species::kChrysanthemum : Species::kCantaloupe;
    }
    std::vector<DetectionResult> expected;
    for (int f = 0; f < 3; ++f) {
      auto one = DetectFlowers(images[f], options[f]);
      ASSERT_TRUE(one.ok()) << one.error().message;
      flowers_seen += one->flowers.size();
      expected.push_back(std::move(*one));
    }
    for (const int frames : {1, 2, 3}) {
      for (const int threads : {1, 2, 3}) {
        std::atomic<int> side_runs{0};
        const std::vector<cv::Mat> some(images.begin(), images.begin() + frames);
        std::vector<const DetectorOptions*> some_options;
        for (int f = 0; f < frames; ++f) some_options.push_back(&options[f]);
        auto got = internal::DetectFlowersOnCores(some, some_options, threads, {[&] { ++side_runs; }});
        ASSERT_TRUE(got.ok()) << got.error().message;
        ASSERT_EQ(got->size(), static_cast<size_t>(frames));
        EXPECT_EQ(side_runs.load(), 1);
        for (int f = 0; f < frames; ++f) {
          ExpectSameDetections((*got)[f], expected[f],
                               "trial " + std::to_string(trial) + ", " + std::to_string(frames) + " frames, " +
                                   std::to_string(threads) + " threads, frame " + std::to_string(f));
        }
      }
    }
  }
  EXPECT_GT(flowers_seen, 40u);
}

TEST(DetectFlowersOnCores, AFrameErrorIsDetectFlowersError) {
  const cv::Mat good = DrawScene({320, 240}, Flowers(), false);
  const cv::Mat empty;
  DetectorOptions options;
  const auto expected = DetectFlowers(empty, options);
  ASSERT_FALSE(expected.ok());
  const auto got = internal::DetectFlowersOnCores({good, empty}, {&options, &options}, 2);
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.error().message, expected.error().message);
  EXPECT_FALSE(internal::DetectFlowersOnCores({good}, {&options, &options}, 2).ok());
}

// Every job of every list runs once, after its list's first step; lists without jobs (side
// steps) and more lists than threads included.
TEST(RunStagedJobs, RunsEveryJobOnceAfterItsListsFirstStep) {
  cv::RNG rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    const int lists = rng.uniform(1, 6);
    const int threads = rng.uniform(0, 4);
    std::vector<int> counts(lists);
    for (int& c : counts) c = rng.uniform(0, 30);
    std::vector<std::atomic<bool>> stepped(lists);
    std::mutex mutex;
    std::vector<std::vector<int>> runs(lists);
    bool early = false;
    std::vector<std::function<int()>> steps;
    for (int i = 0; i < lists; ++i) {
      runs[i].assign(counts[i], 0);
      steps.push_back([&, i] {
        volatile double spin = 0.0;
        for (int k = 0; k < 20000 * (i + 1); ++k) spin = spin + k;  // unequal first steps
        stepped[i] = true;
        return counts[i];
      });
    }
    internal::RunStagedJobs(threads, steps, [&](int list, int job) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!stepped[list]) early = true;
      ++runs[list][job];
    });
    EXPECT_FALSE(early) << "trial " << trial;
    for (int i = 0; i < lists; ++i) {
      for (int j = 0; j < counts[i]; ++j) ASSERT_EQ(runs[i][j], 1) << "trial " << trial << " list " << i << " job " << j;
    }
  }
}

}  // namespace
}  // namespace anthesis::vision
