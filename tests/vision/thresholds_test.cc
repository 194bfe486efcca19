#include "vision/thresholds.h"

#include <array>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace anthesis::vision {
namespace {

Histogram256 Spikes(std::initializer_list<std::pair<int, double>> spikes) {
  Histogram256 h{};
  for (auto [level, count] : spikes) h[level] = count;
  return h;
}

TEST(TwoLevelThresholds, KnownHistogramPicksMu1WhenTheMassBelowTheMeanIsSmaller) {
  // 10 px at 0, 10 at 100, 20 at 200: mean 125; |deviations| 125, 25, 75 -> MAD 75.
  // mu1 = 50, mu2 = 200. Mass in [50, 125] = p(100) = 0.25; in [125, 200] = p(200) = 0.5.
  const auto t = ComputeTwoLevelThresholds(Spikes({{0, 10}, {100, 10}, {200, 20}}));
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_DOUBLE_EQ(t->lambda_a, 125.0);
  EXPECT_DOUBLE_EQ(t->lambda_g, 75.0);
  EXPECT_DOUBLE_EQ(t->mu1, 50.0);
  EXPECT_DOUBLE_EQ(t->mu2, 200.0);
  EXPECT_DOUBLE_EQ(t->mass_lower, 0.25);
  EXPECT_DOUBLE_EQ(t->mass_upper, 0.5);
  EXPECT_TRUE(t->global_is_mu1);
  EXPECT_DOUBLE_EQ(t->global, 50.0);
}

TEST(TwoLevelThresholds, KnownHistogramPicksMu2WhenTheMassAboveTheMeanIsSmaller) {
  // A small bright object on a dark background: 30 px at 40, 10 at 60, 10 at 240.
  // mean = (1200 + 600 + 2400) / 50 = 84. |dev| = 44, 24, 156 -> MAD = (1320 + 240 + 1560) / 50
  // = 62.4. mu1 = 21.6 (-> 22), mu2 = 146.4 (-> 146). Mass in [22, 84] = 40/50 = 0.8;
  // in [84, 146] = 0. Not smaller below, so T = mu2.
  const auto t = ComputeTwoLevelThresholds(Spikes({{40, 30}, {60, 10}, {240, 10}}));
  ASSERT_TRUE(t.ok());
  EXPECT_NEAR(t->lambda_a, 84.0, 1e-12);
  EXPECT_NEAR(t->lambda_g, 62.4, 1e-12);
  EXPECT_NEAR(t->mu1, 21.6, 1e-12);
  EXPECT_NEAR(t->mu2, 146.4, 1e-12);
  EXPECT_NEAR(t->mass_lower, 0.8, 1e-12);
  EXPECT_NEAR(t->mass_upper, 0.0, 1e-12);
  EXPECT_FALSE(t->global_is_mu1);
  EXPECT_NEAR(t->global, 146.4, 1e-12);
}

TEST(TwoLevelThresholds, UsesTheAbsoluteDeviationNotTheSignedOne) {
  // The signed mean deviation is always 0 (paper's literal eq 3); the absolute one is not.
  const auto t = ComputeTwoLevelThresholds(Spikes({{10, 1}, {30, 1}}));
  ASSERT_TRUE(t.ok());
  EXPECT_DOUBLE_EQ(t->lambda_g, 10.0);
  EXPECT_LT(t->mu1, t->mu2);
}

TEST(TwoLevelThresholds, BinarisesTheBrightClassOfATinyImage) {
  // 2x4 image: levels 0 0 100 100 / 200 200 200 200 -> the histogram of the first test, x0.2.
  cv::Mat img = (cv::Mat_<uint8_t>(2, 4) << 0, 0, 100, 100, 200, 200, 200, 200);
  const auto h = ComputeHistogram(img);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ((*h)[0], 2.0);
  EXPECT_EQ((*h)[100], 2.0);
  EXPECT_EQ((*h)[200], 4.0);
  const auto t = ComputeTwoLevelThresholds(*h);
  ASSERT_TRUE(t.ok());
  EXPECT_DOUBLE_EQ(t->global, 50.0);
  const auto mask = ThresholdAbove(img, t->global);
  ASSERT_TRUE(mask.ok());
  const cv::Mat expected = (cv::Mat_<uint8_t>(2, 4) << 0, 0, 255, 255, 255, 255, 255, 255);
  EXPECT_EQ(cv::countNonZero(*mask != expected), 0);
  const auto classes = ClassifyTwoLevel(img, *t);
  ASSERT_TRUE(classes.ok());
  const cv::Mat expected_classes = (cv::Mat_<uint8_t>(2, 4) << 0, 0, 1, 1, 1, 1, 1, 1);
  EXPECT_EQ(cv::countNonZero(*classes != expected_classes), 0);
}

TEST(TwoLevelThresholds, MaskedHistogramCountsOnlyMaskedPixels) {
  cv::Mat img = (cv::Mat_<uint8_t>(1, 4) << 5, 5, 9, 9);
  cv::Mat mask = (cv::Mat_<uint8_t>(1, 4) << 0, 1, 1, 0);
  const auto h = ComputeHistogram(img, mask);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ((*h)[5], 1.0);
  EXPECT_EQ((*h)[9], 1.0);
}

TEST(OtsuThreshold, MatchesOpenCvOnANoisyBimodalImage) {
  cv::Mat img(64, 64, CV_8UC1);
  cv::RNG rng(3);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const double mean = x < 40 ? 70 : 180;
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(rng.gaussian(15) + mean);
    }
  }
  cv::Mat ignored;
  const double expected = cv::threshold(img, ignored, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  const auto t = OtsuThreshold(*ComputeHistogram(img));
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(*t, static_cast<int>(expected));
  EXPECT_GT(*t, 90);
  EXPECT_LT(*t, 160);
}

TEST(OtsuThreshold, SeparatesTwoSpikes) {
  const auto t = OtsuThreshold(Spikes({{20, 50}, {200, 50}}));
  ASSERT_TRUE(t.ok());
  EXPECT_GE(*t, 20);
  EXPECT_LT(*t, 200);
}

TEST(Thresholds, RejectEmptyAndInvalidHistograms) {
  Histogram256 empty{};
  EXPECT_FALSE(ComputeTwoLevelThresholds(empty).ok());
  EXPECT_FALSE(OtsuThreshold(empty).ok());
  Histogram256 bad{};
  bad[3] = -1.0;
  bad[4] = 5.0;
  EXPECT_FALSE(ComputeTwoLevelThresholds(bad).ok());
  bad[3] = std::nan("");
  EXPECT_FALSE(OtsuThreshold(bad).ok());
  cv::Mat img(4, 4, CV_8UC1, cv::Scalar(1));
  EXPECT_FALSE(ThresholdAbove(img, std::nan("")).ok());
  EXPECT_FALSE(ComputeHistogram(cv::Mat()).ok());
  EXPECT_FALSE(ComputeHistogram(cv::Mat(4, 4, CV_32FC1)).ok());
}

TEST(Histogram, CountsEveryLevelWhateverTheRunsOfZeros) {
  // Mostly-zero images (the 32-pixel runs of level 0 are counted at once), widths around the
  // runs, a sub-matrix view: every bin equals a plain count.
  cv::RNG rng(31);
  for (int width : {1, 31, 32, 33, 64, 95, 640}) {
    cv::Mat big(7, width + 3, CV_8UC1);
    rng.fill(big, cv::RNG::UNIFORM, 0, 256);
    cv::Mat sparse;
    cv::Mat keep = big > 230;
    big.copyTo(sparse, keep);  // zeros elsewhere
    for (const cv::Mat& img : {sparse, cv::Mat(sparse(cv::Rect(2, 1, width, 5))), cv::Mat(big(cv::Rect(1, 0, width, 7)))}) {
      std::array<double, 256> expected{};
      for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < img.cols; ++x) expected[img.at<uint8_t>(y, x)] += 1.0;
      }
      const auto h = ComputeHistogram(img);
      ASSERT_TRUE(h.ok());
      for (int i = 0; i < 256; ++i) ASSERT_EQ((*h)[i], expected[i]) << "width " << width << " level " << i;
    }
  }
  const auto zeros = ComputeHistogram(cv::Mat::zeros(480, 640, CV_8UC1));
  EXPECT_EQ((*zeros)[0], 640.0 * 480.0);
}

}  // namespace
}  // namespace anthesis::vision
