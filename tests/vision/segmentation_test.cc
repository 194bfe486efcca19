#include "vision/segmentation.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "tests/vision/synthetic_flowers.h"
#include "vision/segmentation_metrics.h"

namespace anthesis::vision {
namespace {

using testing::DrawScene;
using testing::SyntheticFlower;

std::vector<SyntheticFlower> TwoFlowers() {
  SyntheticFlower a;
  a.centre = {70, 60};
  a.semi_major = 35;
  a.semi_minor = 25;
  a.angle_deg = 15;
  a.pistil_offset = {5, -4};
  a.pistil_radius = 8;  // a quarter of the head, as in both papers' flowers
  SyntheticFlower b;
  b.centre = {180, 110};
  b.semi_major = 28;
  b.semi_minor = 26;
  b.pistil_offset = {-3, 2};
  b.pistil_radius = 6;
  return {a, b};
}

class EveryMethod : public ::testing::TestWithParam<std::tuple<Species, SegmentationMethod>> {};

TEST_P(EveryMethod, SegmentsSyntheticFlowersWithTheirCentres) {
  const auto [species, method] = GetParam();
  cv::Mat truth;
  const cv::Mat img = DrawScene({256, 160}, TwoFlowers(), species == Species::kChrysanthemum, &truth);
  SegmentationOptions options;
  options.method = method;
  const auto seg = SegmentFlowers(img, species, options);
  ASSERT_TRUE(seg.ok()) << seg.error().message;
  ASSERT_EQ(seg->mask.size(), img.size());
  ASSERT_EQ(seg->mask.type(), CV_8UC1);
  const auto score = ScoreMask(seg->mask, truth);
  ASSERT_TRUE(score.ok());
  EXPECT_GT(score->f1, 0.95) << SegmentationMethodName(method) << " on " << SpeciesName(species);
  EXPECT_EQ(seg->mask.at<uint8_t>(56, 75), 255) << "the pistil/stamen belongs to the flower";
  EXPECT_FALSE(seg->timings.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Species, EveryMethod,
    ::testing::Values(std::tuple{Species::kCantaloupe, SegmentationMethod::kBest},
                      std::tuple{Species::kCantaloupe, SegmentationMethod::kTwoLevel},
                      std::tuple{Species::kChrysanthemum, SegmentationMethod::kBest},
                      std::tuple{Species::kChrysanthemum, SegmentationMethod::kTwoLevel},
                      std::tuple{Species::kChrysanthemum, SegmentationMethod::kOtsu},
                      std::tuple{Species::kChrysanthemum, SegmentationMethod::kFcm},
                      std::tuple{Species::kChrysanthemum, SegmentationMethod::kFcmPixel}));

TEST(SegmentFlowers, TwoLevelReportsItsThresholds) {
  const cv::Mat img = DrawScene({256, 160}, TwoFlowers(), false);
  SegmentationOptions options;
  options.method = SegmentationMethod::kTwoLevel;
  const auto seg = SegmentFlowers(img, Species::kCantaloupe, options);
  ASSERT_TRUE(seg.ok());
  ASSERT_TRUE(seg->two_level.has_value());
  EXPECT_EQ(seg->grey, GreyTransform::kYellowness);
  EXPECT_LT(seg->two_level->mu1, seg->two_level->mu2);
  EXPECT_DOUBLE_EQ(seg->threshold, seg->two_level->global + seg->dead_zone);
  EXPECT_EQ(seg->dead_zone, options.yellowness_dead_zone);
}

TEST(SegmentFlowers, TwoLevelDeadZoneKeepsTheThresholdOutOfDimLeafNoise) {
  // A dim scene: leaves whose yellowness scatters over levels 0..19, one small flower (1.5 %).
  cv::Mat img(240, 320, CV_8UC3);
  cv::RNG rng(7);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(80 - rng.uniform(0, 12)), 80, 80);  // B, G, R
    }
  }
  cv::Mat truth = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::circle(img, {160, 120}, 19, cv::Scalar(40, 200, 200), cv::FILLED);
  cv::circle(truth, {160, 120}, 19, cv::Scalar(255), cv::FILLED);
  const cv::Mat yellow = *ComputeGrey(img, GreyTransform::kYellowness);
  double leaf_max = 0.0;
  cv::minMaxLoc(yellow, nullptr, &leaf_max, nullptr, nullptr, truth == 0);
  ASSERT_LT(leaf_max, 20.0);
  SegmentationOptions options;
  options.method = SegmentationMethod::kTwoLevel;
  options.yellowness_dead_zone = 0;  // paper C's rule on the plain yellowness image
  const auto plain = SegmentFlowers(img, Species::kCantaloupe, options);
  ASSERT_TRUE(plain.ok());
  EXPECT_LT(plain->threshold, leaf_max) << "T falls inside the leaves' noise";
  EXPECT_LT(ScoreMask(plain->mask, truth)->f1, 0.5);
  options.yellowness_dead_zone = 20;
  const auto dead = SegmentFlowers(img, Species::kCantaloupe, options);
  ASSERT_TRUE(dead.ok());
  EXPECT_EQ(dead->dead_zone, 20);
  EXPECT_GT(dead->threshold, leaf_max);
  EXPECT_DOUBLE_EQ(dead->threshold, dead->two_level->global + 20);
  EXPECT_GT(ScoreMask(dead->mask, truth)->f1, 0.97);
  options.yellowness_dead_zone = -1;
  EXPECT_FALSE(SegmentFlowers(img, Species::kCantaloupe, options).ok());
}

TEST(SegmentFlowers, FastAndPixelFcmGiveTheSameMask) {
  const cv::Mat img = DrawScene({256, 160}, TwoFlowers(), true);
  SegmentationOptions fast;
  fast.method = SegmentationMethod::kFcm;
  SegmentationOptions pixel;
  pixel.method = SegmentationMethod::kFcmPixel;
  const auto a = SegmentFlowers(img, Species::kChrysanthemum, fast);
  const auto b = SegmentFlowers(img, Species::kChrysanthemum, pixel);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(cv::countNonZero(a->fcm_classes != b->fcm_classes), 0);
  EXPECT_EQ(cv::countNonZero(a->mask != b->mask), 0);
  EXPECT_EQ(a->fcm_centres.size(), 3u);
}

TEST(SegmentFlowers, BadInputsAreErrorsNotCrashes) {
  const SegmentationOptions options;
  EXPECT_FALSE(SegmentFlowers(cv::Mat(), Species::kCantaloupe, options).ok());
  EXPECT_FALSE(SegmentFlowers(cv::Mat(64, 64, CV_8UC1, cv::Scalar(9)), Species::kCantaloupe, options).ok());
  EXPECT_FALSE(SegmentFlowers(cv::Mat(64, 64, CV_32FC3, cv::Scalar(0.5)), Species::kCantaloupe, options).ok());
  cv::Mat tiny(8, 8, CV_8UC3);
  cv::randu(tiny, 0, 255);
  EXPECT_FALSE(SegmentFlowers(tiny, Species::kCantaloupe, options).ok());
  for (auto method : {SegmentationMethod::kBest, SegmentationMethod::kTwoLevel, SegmentationMethod::kOtsu,
                      SegmentationMethod::kFcm, SegmentationMethod::kFcmPixel}) {
    SegmentationOptions o;
    o.method = method;
    const auto black = SegmentFlowers(cv::Mat(64, 64, CV_8UC3, cv::Scalar(0, 0, 0)), Species::kChrysanthemum, o);
    ASSERT_FALSE(black.ok());
    EXPECT_NE(black.error().message.find("uniform"), std::string::npos);
    EXPECT_FALSE(SegmentFlowers(cv::Mat(64, 64, CV_8UC3, cv::Scalar(255, 255, 255)), Species::kCantaloupe, o).ok());
  }
  SegmentationOptions nan_options;
  nan_options.fcm.epsilon = std::nan("");
  const cv::Mat img = DrawScene({64, 64}, {}, false);
  EXPECT_FALSE(SegmentFlowers(img, Species::kChrysanthemum, nan_options).ok());
  nan_options = SegmentationOptions{};
  nan_options.best.hole_close_fraction = std::nan("");
  EXPECT_FALSE(SegmentFlowers(img, Species::kCantaloupe, nan_options).ok());
}

TEST(SegmentFlowers, AFlowerlessLeafImageGivesAnAlmostEmptyBestMask) {
  const cv::Mat img = DrawScene({200, 150}, {}, false);
  const auto seg = SegmentFlowers(img, Species::kCantaloupe, SegmentationOptions{});
  ASSERT_TRUE(seg.ok()) << seg.error().message;
  EXPECT_LT(cv::countNonZero(seg->mask), 0.01 * img.total());
}

TEST(MethodNames, RoundTrip) {
  for (auto m : {SegmentationMethod::kBest, SegmentationMethod::kTwoLevel, SegmentationMethod::kOtsu,
                 SegmentationMethod::kFcm, SegmentationMethod::kFcmPixel}) {
    const auto parsed = ParseSegmentationMethod(SegmentationMethodName(m));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, m);
  }
  EXPECT_FALSE(ParseSegmentationMethod("kmeans").ok());
  for (auto t : {GreyTransform::kLuma, GreyTransform::kRed, GreyTransform::kYellowness, GreyTransform::kLabB,
                 GreyTransform::kWhiteness, GreyTransform::kSaturation}) {
    EXPECT_EQ(*ParseGreyTransform(GreyTransformName(t)), t);
  }
  EXPECT_FALSE(ParseGreyTransform("blue").ok());
}

TEST(GreyTransforms, YellownessIsHighOnYellowAndLowOnLeavesAndWhite) {
  cv::Mat img(1, 4, CV_8UC3);
  img.at<cv::Vec3b>(0, 0) = {40, 200, 230};   // yellow petal (BGR)
  img.at<cv::Vec3b>(0, 1) = {50, 200, 150};   // bright yellow-green leaf
  img.at<cv::Vec3b>(0, 2) = {240, 240, 240};  // white
  img.at<cv::Vec3b>(0, 3) = {60, 90, 120};    // brown soil
  const auto y = ComputeGrey(img, GreyTransform::kYellowness);
  ASSERT_TRUE(y.ok());
  // min(230, 200) - 40 = 160, times round(256 / sqrt(230 / 255)) = 270, >> 8: 168.
  EXPECT_EQ(y->at<uint8_t>(0, 0), 168);
  EXPECT_EQ(y->at<uint8_t>(0, 1), 0);  // 150 - 50 - 4 * 50 < 0
  EXPECT_EQ(y->at<uint8_t>(0, 2), 0);
  // 90 - 60 = 30, times round(256 / sqrt(120 / 255)) = 373, >> 8: 43.
  EXPECT_EQ(y->at<uint8_t>(0, 3), 43);
  const auto w = ComputeGrey(img, GreyTransform::kWhiteness);
  EXPECT_EQ(w->at<uint8_t>(0, 2), 240);
  EXPECT_EQ(w->at<uint8_t>(0, 0), 40);
}

// The per-pixel definitions, one pixel at a time (the library computes 16 at a time where
// the CPU has AVX2, the rest of each row one by one).
uint8_t YellownessOf(int b, int g, int r) {
  const int hi = std::max(b, std::max(g, r));
  const int gain = hi < 25 ? 0 : static_cast<int>(256.0 / std::sqrt(hi / 255.0) + 0.5);
  const int y = std::max(0, std::min(r, g) - b - 4 * std::max(0, g - r));
  return static_cast<uint8_t>(std::min(255, (y * gain) >> 8));
}
uint8_t WhitenessOf(int b, int g, int r) { return static_cast<uint8_t>(std::min(b, std::min(g, r))); }
uint8_t SaturationOf(int b, int g, int r) {
  const int hi = std::max(b, std::max(g, r));
  const int lo = std::min(b, std::min(g, r));
  const int inverse = hi == 0 ? 0 : static_cast<int>((255 << 12) / double(hi) + 0.5);
  return static_cast<uint8_t>(((hi - lo) * inverse + (1 << 11)) >> 12);
}

TEST(GreyTransforms, EveryPixelEqualsItsDefinitionWhateverTheWidthAndLayout) {
  // Random colours (and near-yellow ones, where every term of the yellowness matters), widths
  // around the 16-pixel blocks, a continuous image and a sub-matrix view.
  cv::RNG rng(23);
  int yellow_levels = 0;
  for (int width : {1, 15, 16, 17, 31, 33, 47, 64, 99, 640}) {
    cv::Mat big(9, width + 5, CV_8UC3);
    rng.fill(big, cv::RNG::UNIFORM, 0, 256);
    for (int y = 0; y < big.rows; y += 2) {
      for (int x = 0; x < big.cols; ++x) {
        const int r = rng.uniform(0, 256);
        big.at<cv::Vec3b>(y, x) = {static_cast<uint8_t>(rng.uniform(0, r + 1)),
                                   static_cast<uint8_t>(std::clamp(r + rng.uniform(-40, 10), 0, 255)), static_cast<uint8_t>(r)};
      }
    }
    for (const cv::Mat& img : {cv::Mat(big(cv::Rect(0, 0, width, big.rows)).clone()), cv::Mat(big(cv::Rect(3, 1, width, 7)))}) {
      const cv::Mat yellow = *ComputeGrey(img, GreyTransform::kYellowness);
      const cv::Mat white = *ComputeGrey(img, GreyTransform::kWhiteness);
      const cv::Mat saturation = *ComputeGrey(img, GreyTransform::kSaturation);
      for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < img.cols; ++x) {
          const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
          ASSERT_EQ(yellow.at<uint8_t>(y, x), YellownessOf(p[0], p[1], p[2])) << width << " " << x << "," << y;
          ASSERT_EQ(white.at<uint8_t>(y, x), WhitenessOf(p[0], p[1], p[2])) << width << " " << x << "," << y;
          ASSERT_EQ(saturation.at<uint8_t>(y, x), SaturationOf(p[0], p[1], p[2])) << width << " " << x << "," << y;
          yellow_levels += yellow.at<uint8_t>(y, x) > 0 ? 1 : 0;
        }
      }
    }
  }
  EXPECT_GT(yellow_levels, 1000);  // the yellowness was not all zero
  // Every colour with one channel at the extremes: the gain table's ends, saturation of black.
  cv::Mat edges(1, 256 * 4, CV_8UC3);
  for (int v = 0; v < 256; ++v) {
    edges.at<cv::Vec3b>(0, 4 * v) = {0, static_cast<uint8_t>(v), static_cast<uint8_t>(v)};
    edges.at<cv::Vec3b>(0, 4 * v + 1) = {static_cast<uint8_t>(v), static_cast<uint8_t>(v), 255};
    edges.at<cv::Vec3b>(0, 4 * v + 2) = {0, 0, static_cast<uint8_t>(v)};
    edges.at<cv::Vec3b>(0, 4 * v + 3) = {static_cast<uint8_t>(v), static_cast<uint8_t>(v), static_cast<uint8_t>(v)};
  }
  const cv::Mat yellow = *ComputeGrey(edges, GreyTransform::kYellowness);
  const cv::Mat saturation = *ComputeGrey(edges, GreyTransform::kSaturation);
  for (int x = 0; x < edges.cols; ++x) {
    const cv::Vec3b p = edges.at<cv::Vec3b>(0, x);
    ASSERT_EQ(yellow.at<uint8_t>(0, x), YellownessOf(p[0], p[1], p[2])) << x;
    ASSERT_EQ(saturation.at<uint8_t>(0, x), SaturationOf(p[0], p[1], p[2])) << x;
  }
}

}  // namespace
}  // namespace anthesis::vision
