// The locators' ROI disparity schedule on the two cores (vision/internal/locator_common.h):
// which ROIs run alone, and that the merged map is the matcher's own.
#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vision/disparity.h"
#include "vision/internal/locator_common.h"

namespace anthesis::vision {
namespace {

cv::Mat Texture(cv::Size size, uint64_t seed) {
  cv::Mat noise(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  cv::Mat out;
  noise.convertTo(out, CV_8U);
  return out;
}

TEST(RoiSchedule, RunsAloneOnlyTheRoisThatWouldKeepOneCoreBusyAlone) {
  EXPECT_EQ(internal::RoisToRunAlone({}), 0u);
  EXPECT_EQ(internal::RoisToRunAlone({5e6}), 0u);                // one ROI: the matcher splits it
  EXPECT_EQ(internal::RoisToRunAlone({5e6, 1e5, 1e5, 1e5}), 1u);  // a whole-range stamen and small ones
  EXPECT_EQ(internal::RoisToRunAlone({1e6, 9e5, 8e5}), 1u);       // three flowers of a size: 1.8e6 -> 1.5e6
  EXPECT_EQ(internal::RoisToRunAlone({1e5, 1e5, 1e5, 1e5}), 0u);  // even: nothing to gain
  EXPECT_EQ(internal::RoisToRunAlone({2e5, 2e5}), 0u);            // one each
  EXPECT_EQ(internal::RoisToRunAlone({3e6, 2.9e6, 1e4}), 0u);     // two large ones: one each already
  EXPECT_EQ(internal::RoisToRunAlone({5e6, 2.5e6, 1e5, 1e5, 1e5, 1e5}), 2u);  // both large ones alone
}

TEST(RoiSchedule, TheMergedMapIsTheMatchersOwnWhicheverRoisRunAlone) {
  // A textured pair 7 px apart; ROI sets that run all together, one alone, two alone, with
  // overlaps between ROIs run alone and ROIs run together, and ROIs cut by the image border.
  const cv::Mat left = Texture({320, 160}, 3);
  cv::Mat right;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 7, 0, 1, 0);
  cv::warpAffine(left, right, shift, left.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  DisparityOptions options;
  options.max_disparity = 60;
  auto matcher = StereoMatcher::Create(options);
  ASSERT_TRUE(matcher.ok());
  const std::vector<std::vector<DisparityRoi>> sets = {
      {{{100, 40, 20, 20}, 0, 15}, {{150, 40, 20, 20}, 0, 15}},                                 // even
      {{{200, 50, 90, 70}, -1, -1}, {{40, 20, 10, 10}, 0, 15}, {{60, 100, 12, 12}, 0, 15}},    // one large
      {{{120, 30, 80, 60}, -1, -1}, {{130, 40, 30, 30}, 0, 15}, {{300, 120, 40, 60}, 0, 15}},  // overlap
      {{{20, 20, 120, 100}, -1, -1}, {{40, 40, 50, 60}, -1, -1}, {{250, 100, 10, 10}, 0, 15},  // two alone,
       {{270, 120, 10, 10}, 0, 15}, {{290, 10, 10, 10}, 0, 15}, {{230, 60, 10, 10}, 0, 15}},   // overlapping
  };
  int alone_sets = 0;
  for (size_t s = 0; s < sets.size(); ++s) {
    const auto expected = matcher->ComputeInRois(left, right, sets[s]);
    ASSERT_TRUE(expected.ok());
    const auto got = internal::BalancedRoiDisparity(*matcher, left, right, sets[s]);
    ASSERT_TRUE(got.ok());
    // inf == inf compares equal, so any difference is a real one.
    EXPECT_EQ(cv::countNonZero(*got != expected->disparity), 0) << "set " << s;
    EXPECT_GT(cv::countNonZero(*got < 100.0f), 300) << "set " << s;  // there are valid disparities
    // Which of the sets had ROIs run alone (the path merging several maps).
    std::vector<double> costs;
    for (const DisparityRoi& r : sets[s]) costs.push_back(internal::RoiCost(r, options, left.size()));
    std::sort(costs.begin(), costs.end(), std::greater<>());
    alone_sets += internal::RoisToRunAlone(costs) > 0 ? 1 : 0;
    if (s == 3) {
      EXPECT_EQ(internal::RoisToRunAlone(costs), 2u);
    }
    if (s == 0) {
      EXPECT_EQ(internal::RoisToRunAlone(costs), 0u);
    }
  }
  EXPECT_EQ(alone_sets, 3);
  // One thread: all together, the same map.
  options.threads = 1;
  auto single = StereoMatcher::Create(options);
  const auto expected = single->ComputeInRois(left, right, sets[1]);
  const auto got = internal::BalancedRoiDisparity(*single, left, right, sets[1]);
  ASSERT_TRUE(expected.ok() && got.ok());
  EXPECT_EQ(cv::countNonZero(*got != expected->disparity), 0);
}

}  // namespace
}  // namespace anthesis::vision
