// The locators' ROI disparity schedule on the two cores (vision/internal/locator_common.h):
// which ROIs run alone, and that the merged map is the matcher's own.
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vision/detector.h"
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

// The second view of a fronto-parallel texture `disparity` px away: the left image shifted right.
cv::Mat ShiftedLeft(const cv::Mat& left, double disparity) {
  cv::Mat right;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, disparity, 0, 1, 0);
  cv::warpAffine(left, right, shift, left.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return right;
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
  const cv::Mat right = ShiftedLeft(left, 7);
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

// ComputeInRoisInto and BalancedRoiDisparityInto against their definition: each ROI computed
// on its own by ComputeInRois and copied over the map in ROI order; every other pixel keeps the
// map's value (a sentinel here). The SGM matcher is reused across calls of different sizes,
// so stale workspace memory (its buffers only grow) would show as a difference.
TEST(RoiSchedule, WritingIntoAMapIsEachRoiOnItsOwnCopiedInOrder) {
  const cv::Mat left = Texture({320, 160}, 5);
  const cv::Mat right = ShiftedLeft(left, 9);
  DisparityOptions options;
  options.max_disparity = 60;
  auto matcher = StereoMatcher::Create(options);
  ASSERT_TRUE(matcher.ok());
  constexpr float kSentinel = -7.0f;
  const std::vector<std::vector<DisparityRoi>> sets = {
      {{{200, 50, 90, 70}, -1, -1}, {{40, 20, 10, 10}, 0, 15}, {{60, 100, 12, 12}, 0, 15}},     // one alone
      {{{120, 30, 80, 60}, -1, -1}, {{130, 40, 30, 30}, 0, 15}, {{300, 120, 40, 60}, 0, 15}},   // overlaps
      {{{10, 10, 30, 30}, 0, 15}},                                                               // one ROI
      {{{20, 20, 120, 100}, -1, -1}, {{40, 40, 50, 60}, -1, -1}, {{250, 100, 10, 10}, 0, 15},   // two alone
       {{270, 120, 10, 10}, 0, 15}, {{-5, 150, 30, 30}, 0, 15}},                                 // and a cut one
  };
  for (size_t s = 0; s < sets.size(); ++s) {
    cv::Mat expected(left.size(), CV_32FC1, cv::Scalar(kSentinel));
    for (const DisparityRoi& roi : sets[s]) {
      auto fresh = StereoMatcher::Create(options);  // nothing run before
      const auto one = fresh->ComputeInRois(left, right, std::vector<DisparityRoi>{roi});
      ASSERT_TRUE(one.ok());
      const cv::Rect r = roi.rect & cv::Rect(0, 0, left.cols, left.rows);
      one->disparity(r).copyTo(expected(r));
    }
    cv::Mat into(left.size(), CV_32FC1, cv::Scalar(kSentinel));
    ASSERT_TRUE(matcher->ComputeInRoisInto(left, right, sets[s], into).ok());
    EXPECT_EQ(cv::countNonZero(into != expected), 0) << "set " << s;
    cv::Mat balanced(left.size(), CV_32FC1, cv::Scalar(kSentinel));
    ASSERT_TRUE(internal::BalancedRoiDisparityInto(*matcher, left, right, sets[s], balanced).ok());
    EXPECT_EQ(cv::countNonZero(balanced != expected), 0) << "set " << s;
    EXPECT_GT(cv::countNonZero(into == kSentinel), 1000) << "set " << s;  // outside the ROIs: kept
    EXPECT_GT(cv::countNonZero((into > 0.0f) & (into < 100.0f)), 100) << "set " << s;  // valid disparities
  }
  // The map must fit the pair.
  cv::Mat small(10, 10, CV_32FC1);
  EXPECT_FALSE(matcher->ComputeInRoisInto(left, right, sets[0], small).ok());
  cv::Mat wrong_type(left.size(), CV_8UC1);
  EXPECT_FALSE(matcher->ComputeInRoisInto(left, right, sets[0], wrong_type).ok());
}

// LabelBoxes (the binocular locator's stamen boxes, scanned by runs) against its definition:
// the union of each labelled pixel's 1x1 rectangle. Random blobs, labels touching each other,
// runs at both row ends and of widths 1-9 (the four-pixel zero skip's edges), a frame of 1 px.
TEST(LabelBoxes, AreTheBoundingBoxesOfEachLabelsPixels) {
  cv::RNG rng(11);
  for (int trial = 0; trial < 60; ++trial) {
    const int cols = trial == 0 ? 1 : rng.uniform(1, 90);
    const int rows = trial == 0 ? 1 : rng.uniform(1, 40);
    cv::Mat labels(rows, cols, CV_16UC1, cv::Scalar(0));
    const int blobs = rng.uniform(0, 8);
    for (int b = 0; b < blobs; ++b) {
      const int id = rng.uniform(1, 6) * (b % 2 == 0 ? 1 : 9000);  // small and large ids, repeats
      const cv::Point centre(rng.uniform(0, cols), rng.uniform(0, rows));
      if (rng.uniform(0, 2) == 0) {
        cv::circle(labels, centre, rng.uniform(0, 6), cv::Scalar(id), cv::FILLED);
      } else {
        cv::line(labels, cv::Point(0, centre.y), cv::Point(rng.uniform(0, 10), centre.y), cv::Scalar(id));
        cv::line(labels, cv::Point(cols - 1, centre.y), cv::Point(cols - 1 - rng.uniform(0, 10), centre.y),
                 cv::Scalar(id + 1));
      }
    }
    for (int k = 0; k < rng.uniform(0, 20); ++k) {  // specks
      labels.at<uint16_t>(rng.uniform(0, rows), rng.uniform(0, cols)) = static_cast<uint16_t>(rng.uniform(1, 4));
    }
    std::map<int, cv::Rect> expected;
    for (int y = 0; y < rows; ++y) {
      for (int x = 0; x < cols; ++x) {
        const int id = labels.at<uint16_t>(y, x);
        if (id == 0) continue;
        auto [it, fresh] = expected.try_emplace(id, x, y, 1, 1);
        if (!fresh) it->second |= cv::Rect(x, y, 1, 1);
      }
    }
    EXPECT_EQ(internal::LabelBoxes(labels), expected) << "trial " << trial;
  }
  // A sub-image (rows with a step) reads only its own pixels.
  cv::Mat frame(20, 40, CV_16UC1, cv::Scalar(7));
  frame(cv::Rect(10, 5, 20, 10)).setTo(0);
  frame(cv::Rect(12, 6, 3, 2)).setTo(4);
  const std::map<int, cv::Rect> inside = internal::LabelBoxes(frame(cv::Rect(10, 5, 20, 10)));
  ASSERT_EQ(inside.size(), 1u);
  EXPECT_EQ(inside.at(4), cv::Rect(2, 1, 3, 2));
}

// MaskedLabelImage (the binocular locator's stamen labels, each outline filled only within the
// box of the masked pixels under it) against its definition: LabelImage's whole-outline fills,
// cleared where the mask is not set. Random overlapping outlines (convex and concave, some
// reaching past the frame, degenerate ones of 1-2 points), masks of blobs and specks (some
// outlines with none under them), and a mask with nothing set.
TEST(LabelImage, MaskedIsTheWholeFillClearedOutsideTheMask) {
  cv::RNG rng(23);
  for (int trial = 0; trial < 80; ++trial) {
    const cv::Size size(rng.uniform(8, 160), rng.uniform(8, 120));
    DetectionResult d;
    const int flowers = rng.uniform(0, 7);
    for (int i = 0; i < flowers; ++i) {
      FlowerDetection f;
      f.id = i + 1;
      const cv::Point2d c(rng.uniform(-10, size.width + 10), rng.uniform(-10, size.height + 10));
      const double r = rng.uniform(2.0, 40.0);
      const int points = i == 0 && trial % 5 == 0 ? rng.uniform(1, 3) : rng.uniform(3, 30);
      for (int k = 0; k < points; ++k) {
        const double angle = 2.0 * internal::kPi * k / points;
        const double radius = r * rng.uniform(0.3, 1.0);  // concave where it dips
        f.contour.emplace_back(static_cast<int>(std::lround(c.x + radius * std::cos(angle))),
                               static_cast<int>(std::lround(c.y + radius * std::sin(angle))));
      }
      d.flowers.push_back(std::move(f));
    }
    cv::Mat mask(size, CV_8UC1, cv::Scalar(0));
    if (trial % 7 != 0) {
      for (int b = 0; b < rng.uniform(0, 9); ++b) {
        cv::circle(mask, cv::Point(rng.uniform(0, size.width), rng.uniform(0, size.height)), rng.uniform(0, 9),
                   cv::Scalar(255), cv::FILLED);
      }
      for (int k = 0; k < rng.uniform(0, 30); ++k) mask.at<uint8_t>(rng.uniform(0, size.height), rng.uniform(0, size.width)) = 255;
    }
    cv::Mat expected = internal::LabelImage(d, size);
    expected.setTo(0, mask == 0);
    const cv::Mat masked = internal::MaskedLabelImage(d, size, mask);
    ASSERT_EQ(masked.type(), CV_16UC1);
    ASSERT_EQ(masked.size(), size);
    EXPECT_EQ(cv::countNonZero(masked != expected), 0) << "trial " << trial;
  }
}

}  // namespace
}  // namespace anthesis::vision
