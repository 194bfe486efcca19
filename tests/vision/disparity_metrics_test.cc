#include "vision/disparity_metrics.h"

#include <limits>

#include <gtest/gtest.h>

namespace anthesis::vision {
namespace {

TEST(DisparityMetrics, CountsBadAndInvalidPixelsOverKnownTruth) {
  const float inf = std::numeric_limits<float>::infinity();
  const cv::Mat truth = (cv::Mat_<float>(1, 6) << 10, 10, 10, 10, 0, inf);  // last two unknown
  const cv::Mat disparity = (cv::Mat_<float>(1, 6) << 10.5f, 11.5f, 12.5f, inf, 3, 3);
  const auto score = ScoreDisparity(disparity, truth);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->scored_pixels, 4u);
  EXPECT_DOUBLE_EQ(score->bad1, 3.0 / 4.0);  // 1.5, 2.5 off and one invalid
  EXPECT_DOUBLE_EQ(score->bad2, 2.0 / 4.0);  // 2.5 off and one invalid
  EXPECT_DOUBLE_EQ(score->density, 3.0 / 4.0);
  EXPECT_NEAR(score->mean_abs_error_px, (0.5 + 1.5 + 2.5) / 3.0, 1e-9);
}

TEST(DisparityMetrics, MaskRestrictsTheScoredPixels) {
  const cv::Mat truth(2, 2, CV_32FC1, cv::Scalar(5));
  const cv::Mat disparity = (cv::Mat_<float>(2, 2) << 5, 9, 5, 9);
  const cv::Mat mask = (cv::Mat_<uint8_t>(2, 2) << 255, 0, 255, 0);
  const auto score = ScoreDisparity(disparity, truth, mask);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->scored_pixels, 2u);
  EXPECT_DOUBLE_EQ(score->bad2, 0.0);
}

TEST(DisparityMetrics, RejectsMismatchedInputs) {
  EXPECT_FALSE(ScoreDisparity(cv::Mat(2, 2, CV_32FC1), cv::Mat(2, 3, CV_32FC1)).ok());
  EXPECT_FALSE(ScoreDisparity(cv::Mat(2, 2, CV_8UC1), cv::Mat(2, 2, CV_32FC1)).ok());
  EXPECT_FALSE(ScoreDisparity(cv::Mat(2, 2, CV_32FC1, cv::Scalar(1)), cv::Mat(2, 2, CV_32FC1, cv::Scalar(0))).ok());
}

}  // namespace
}  // namespace anthesis::vision
