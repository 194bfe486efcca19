#include "vision/region_depth.h"

#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace anthesis::vision {
namespace {

TEST(RegionDepth, MedianIgnoresOutliersAndInvalidPixels) {
  cv::Mat d(20, 20, CV_32FC1, cv::Scalar(40.0));
  cv::Mat mask(20, 20, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(5, 5, 10, 10)).setTo(255);  // 100 pixels
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0.0f, 0.1f);
  for (int y = 5; y < 15; ++y) {
    for (int x = 5; x < 15; ++x) d.at<float>(y, x) = 30.0f + noise(rng);
  }
  // A few petal pixels at another depth and some invalid ones.
  for (int k = 0; k < 8; ++k) d.at<float>(5, 5 + k) = 18.0f;
  for (int k = 0; k < 5; ++k) d.at<float>(6, 5 + k) = std::numeric_limits<float>::infinity();
  const auto r = RobustRegionDisparity(d, mask);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->region_pixels, 100);
  EXPECT_EQ(r->valid_pixels, 95);
  EXPECT_EQ(r->inliers, 87);
  EXPECT_NEAR(r->disparity_px, 30.0, 0.05);
  EXPECT_NEAR(r->spread_px, 0.1, 0.04);
  EXPECT_GE(r->sigma_px, 0.05);
  EXPECT_LT(r->sigma_px, 0.1);
}

TEST(RegionDepth, ConstantRegionHasTheFloorSigma) {
  cv::Mat d(8, 8, CV_32FC1, cv::Scalar(12.5));
  cv::Mat mask(8, 8, CV_8UC1, cv::Scalar(255));
  RegionDepthOptions options;
  options.disparity_floor_px = 0.07;
  const auto r = RobustRegionDisparity(d, mask, options);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->disparity_px, 12.5);
  EXPECT_DOUBLE_EQ(r->sigma_px, 0.07);
}

TEST(RegionDepth, ErrorsForEmptyOrInvalidRegions) {
  cv::Mat d(8, 8, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat mask(8, 8, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(RobustRegionDisparity(d, mask).ok());  // empty region
  mask.setTo(255);
  const auto invalid = RobustRegionDisparity(d, mask);
  ASSERT_FALSE(invalid.ok());
  EXPECT_NE(invalid.error().message.find("valid disparity"), std::string::npos);
  EXPECT_FALSE(RobustRegionDisparity(d, cv::Mat(4, 4, CV_8UC1, cv::Scalar(255))).ok());
  EXPECT_FALSE(RobustRegionDisparity(cv::Mat(8, 8, CV_8UC1), mask).ok());
}

}  // namespace
}  // namespace anthesis::vision
