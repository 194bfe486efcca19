#include "vision/fcm.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/support/test_data.h"
#include "vision/grey_transform.h"

namespace anthesis::vision {
namespace {

TEST(HistogramFcm, SymmetricTwoSpikesMatchTheHandDerivedFixedPoint) {
  // Spikes of equal weight at 20 and 220, c = 2, m = 1.8. By symmetry v1 = 20 + d and
  // v2 = 220 - d; eq 4 gives the membership a of level 20 in cluster 1 (b = 1 - a is that of
  // level 220), and eq 3 gives d = 200 b^m / (a^m + b^m). Iterate that scalar map directly.
  const double m = 1.8;
  double d = 50.0;  // initial centres 70 and 170 (spread over [20, 220])
  for (int i = 0; i < 10000; ++i) {
    const double a = 1.0 / (1.0 + std::pow(d / (200.0 - d), 2.0 / (m - 1.0)));
    const double b = 1.0 - a;
    const double next = 200.0 * std::pow(b, m) / (std::pow(a, m) + std::pow(b, m));
    if (std::abs(next - d) < 1e-13) break;
    d = next;
  }
  Histogram256 h{};
  h[20] = 500;
  h[220] = 500;
  FcmOptions options;
  options.clusters = 2;
  options.fuzziness = m;
  options.epsilon = 1e-10;
  const auto r = HistogramFcm(h, options);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(r->converged);
  ASSERT_EQ(r->centres.size(), 2u);
  EXPECT_NEAR(r->centres[0], 20.0 + d, 1e-6);
  EXPECT_NEAR(r->centres[1], 220.0 - d, 1e-6);
  EXPECT_EQ(r->level_class[20], 0);
  EXPECT_EQ(r->level_class[220], 1);
  EXPECT_EQ(r->level_class[119], 0);  // unseen levels: nearest centre
  EXPECT_EQ(r->level_class[121], 1);
}

TEST(HistogramFcm, ThreeSpikesGetOneCentreEachWithPaperParameters) {
  // Three peaks (petals, background, stamens, as in paper H's Fig 6d). With c = 3 each centre
  // sits on its peak, up to the pull of the other two (tiny for m = 1.8).
  Histogram256 h{};
  h[25] = 4000;
  h[110] = 9000;
  h[215] = 1500;
  const auto r = HistogramFcm(h, FcmOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->converged);
  ASSERT_EQ(r->centres.size(), 3u);
  EXPECT_NEAR(r->centres[0], 25.0, 0.5);
  EXPECT_NEAR(r->centres[1], 110.0, 0.5);
  EXPECT_NEAR(r->centres[2], 215.0, 0.5);
  EXPECT_EQ(r->level_class[25], 0);
  EXPECT_EQ(r->level_class[110], 1);
  EXPECT_EQ(r->level_class[215], 2);
}

TEST(HistogramFcm, CentresAreTheWeightedMeansOfTheirMemberships) {
  // At convergence eq 3 holds: recompute the centres from eq 4's memberships by hand.
  Histogram256 h{};
  for (int k = 0; k < 256; ++k) h[k] = 1.0 + (k % 7) + (k > 180 ? 20.0 : 0.0);
  FcmOptions options;
  options.epsilon = 1e-9;
  const auto r = HistogramFcm(h, options);
  ASSERT_TRUE(r.ok());
  const double m = options.fuzziness;
  for (int i = 0; i < 3; ++i) {
    double num = 0.0;
    double den = 0.0;
    for (int k = 0; k < 256; ++k) {
      double sum = 0.0;
      for (int j = 0; j < 3; ++j) sum += std::pow(std::abs(k - r->centres[i]) / std::abs(k - r->centres[j]), 2.0 / (m - 1.0));
      const double u = 1.0 / sum;
      num += std::pow(u, m) * h[k] * k;
      den += std::pow(u, m) * h[k];
    }
    EXPECT_NEAR(r->centres[i], num / den, 1e-4) << "centre " << i;
  }
}

cv::Mat ThreeRegionSaturation(cv::Size size, unsigned seed) {
  cv::Mat s(size, CV_8UC1);
  cv::RNG rng(seed);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      const double mean = x < size.width / 3 ? 30 : (x < 2 * size.width / 3 ? 120 : 210);
      s.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(rng.gaussian(18) + mean);
    }
  }
  return s;
}

void ExpectSameLabels(const cv::Mat& saturation) {
  const auto fast = HistogramFcm(*ComputeHistogram(saturation), FcmOptions{});
  const auto pixel = PixelFcm(saturation, FcmOptions{});
  ASSERT_TRUE(fast.ok());
  ASSERT_TRUE(pixel.ok());
  EXPECT_EQ(fast->iterations, pixel->iterations);
  ASSERT_EQ(fast->centres.size(), pixel->centres.size());
  for (size_t i = 0; i < fast->centres.size(); ++i) EXPECT_NEAR(fast->centres[i], pixel->centres[i], 1e-6);
  const auto fast_labels = LabelLevels(saturation, fast->level_class);
  ASSERT_TRUE(fast_labels.ok());
  EXPECT_EQ(cv::countNonZero(*fast_labels != pixel->labels), 0);
  EXPECT_NEAR(fast->objective, pixel->objective, 1e-6 * pixel->objective);
}

TEST(PixelFcm, GivesTheSameLabelsAndCentresAsTheFastFcm) {
  ExpectSameLabels(ThreeRegionSaturation(cv::Size(90, 60), 11));
  ExpectSameLabels(ThreeRegionSaturation(cv::Size(33, 17), 5));
}

TEST(PixelFcm, GivesTheSameLabelsAsTheFastFcmOnARealPhoto) {
  ANTHESIS_REQUIRE_DATA(dir, "flowers-real");
  const cv::Mat photo = cv::imread((dir / "oxford17-256/images/image_0812.jpg").string());
  ASSERT_FALSE(photo.empty());
  ExpectSameLabels(*ComputeGrey(photo, GreyTransform::kSaturation));
}

TEST(Fcm, RejectsTooFewLevelsAndBadOptions) {
  cv::Mat black(20, 20, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(HistogramFcm(*ComputeHistogram(black), FcmOptions{}).ok());
  EXPECT_FALSE(PixelFcm(black, FcmOptions{}).ok());
  cv::Mat two = black.clone();
  two(cv::Rect(0, 0, 10, 20)).setTo(200);
  EXPECT_FALSE(PixelFcm(two, FcmOptions{}).ok());  // two levels, three clusters
  FcmOptions options;
  options.fuzziness = std::nan("");
  EXPECT_FALSE(options.Validate().ok());
  options = FcmOptions{};
  options.fuzziness = 1.0;
  EXPECT_FALSE(options.Validate().ok());
  options = FcmOptions{};
  options.epsilon = 0.0;
  EXPECT_FALSE(options.Validate().ok());
  options = FcmOptions{};
  options.clusters = 1;
  EXPECT_FALSE(HistogramFcm(*ComputeHistogram(two), options).ok());
  EXPECT_FALSE(PixelFcm(cv::Mat(), FcmOptions{}).ok());
  EXPECT_FALSE(PixelFcm(cv::Mat(5, 5, CV_8UC3), FcmOptions{}).ok());
}

TEST(SaturationTransform, MatchesOpenCvHsv) {
  cv::Mat img(37, 41, CV_8UC3);
  cv::RNG(9).fill(img, cv::RNG::UNIFORM, 0, 256);
  img.at<cv::Vec3b>(0, 0) = {0, 0, 0};
  img.at<cv::Vec3b>(0, 1) = {255, 255, 255};
  cv::Mat hsv;
  cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
  cv::Mat expected;
  cv::extractChannel(hsv, expected, 1);
  const auto s = ComputeGrey(img, GreyTransform::kSaturation);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(cv::countNonZero(*s != expected), 0);
}

}  // namespace
}  // namespace anthesis::vision
