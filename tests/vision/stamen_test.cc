#include "vision/stamen.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vision/grey_transform.h"

#include "tests/vision/synthetic_flowers.h"

namespace anthesis::vision {
namespace {

using testing::DrawScene;
using testing::SyntheticFlower;

TEST(FindStamens, CentroidsAreTheMeanPixelPositionsOfEachDisc) {
  SyntheticFlower a;
  a.centre = {60, 50};
  a.semi_major = 30;
  a.semi_minor = 26;
  a.pistil_offset = {4.5, -3.25};
  a.pistil_radius = 7;
  SyntheticFlower b;
  b.centre = {160, 90};
  b.semi_major = 25;
  b.semi_minor = 25;
  b.pistil_offset = {0, 0};
  b.pistil_radius = 5;
  const cv::Mat img = DrawScene({220, 140}, {a, b}, true);
  for (auto source : {StamenSource::kFcm, StamenSource::kYellowness}) {
    StamenOptions options;
    options.source = source;
    const auto stamens = FindStamens(img, cv::Mat(), options);
    ASSERT_TRUE(stamens.ok()) << stamens.error().message;
    ASSERT_EQ(stamens->regions.size(), 2u);
    // Largest first: flower a's 7 px disc, then b's 5 px disc.
    EXPECT_NEAR(stamens->regions[0].centroid.x, 64.5, 0.3);
    EXPECT_NEAR(stamens->regions[0].centroid.y, 46.75, 0.3);
    EXPECT_NEAR(stamens->regions[1].centroid.x, 160.0, 0.3);
    EXPECT_NEAR(stamens->regions[1].centroid.y, 90.0, 0.3);
    EXPECT_NEAR(stamens->regions[0].area_px, M_PI * 49, 25);  // a digital disc of radius 7
    if (source == StamenSource::kFcm) {
      EXPECT_EQ(stamens->fcm_centres.size(), 3u);
    }
  }
}

TEST(FindStamens, ClustersOnlyTheFlowerWhenLeavesAreAsSaturatedAsStamens) {
  SyntheticFlower a;
  a.centre = {60, 50};
  a.pistil_radius = 6;
  cv::Mat truth;
  cv::Mat img = DrawScene({120, 100}, {a}, true, &truth);
  const cv::Mat leaves = DrawScene(img.size(), {}, false);  // noisy saturated green
  leaves.copyTo(img, truth == 0);
  const auto whole = FindStamens(img, cv::Mat(), StamenOptions{});
  ASSERT_TRUE(whole.ok());
  // Whole-image clustering (paper H) lets leaf pixels into the stamen class: many times the disc.
  EXPECT_GT(cv::countNonZero(whole->mask), 4 * M_PI * 36) << "paper H's assumption fails here";
  const auto inside = FindStamens(img, truth, StamenOptions{});
  ASSERT_TRUE(inside.ok());
  ASSERT_EQ(inside->regions.size(), 1u);
  EXPECT_NEAR(inside->regions[0].centroid.x, 60.0, 0.3);
  EXPECT_NEAR(inside->regions[0].centroid.y, 50.0, 0.3);
}

TEST(FindStamens, RestrictsToTheFlowerMask) {
  SyntheticFlower a;
  a.centre = {50, 50};
  a.pistil_radius = 6;
  const cv::Mat img = DrawScene({100, 100}, {a}, true);
  cv::Mat within = cv::Mat::zeros(img.size(), CV_8UC1);
  within(cv::Rect(0, 0, 30, 30)).setTo(255);
  const auto stamens = FindStamens(img, within, StamenOptions{});
  ASSERT_TRUE(stamens.ok());
  EXPECT_TRUE(stamens->regions.empty());
  EXPECT_FALSE(FindStamens(img, cv::Mat(10, 10, CV_8UC1), StamenOptions{}).ok());
  EXPECT_FALSE(FindStamens(cv::Mat(50, 50, CV_8UC3, cv::Scalar(0, 0, 0)), cv::Mat(), StamenOptions{}).ok());
}

// A shaded chrysanthemum whose yellow centre the petal mask left out, its ring of petals open
// on one side: the centre is still found next to the mask; a saturated leaf beside the flower
// is not yellow and stays out.
TEST(FindStamens, TakesAYellowCentreLeftOutOfThePetalMask) {
  SyntheticFlower a;
  a.centre = {60, 50};
  a.semi_major = 30;
  a.semi_minor = 28;
  a.pistil_radius = 6;
  SyntheticFlower b = a;  // a sunlit flower, centre inside its mask
  b.centre = {160, 50};
  b.semi_major = 26;
  b.semi_minor = 26;
  b.pistil_radius = 5;  // smaller: listed after a's
  cv::Mat truth;
  cv::Mat img = DrawScene({200, 100}, {a, b}, true, &truth);
  cv::rectangle(img, cv::Rect(91, 30, 14, 40), cv::Scalar(30, 160, 40), cv::FILLED);  // a leaf
  cv::Mat petals = truth.clone();
  cv::circle(petals, {60, 50}, 7, cv::Scalar(0), cv::FILLED);               // the centre left out
  cv::rectangle(petals, cv::Rect(58, 50, 5, 30), cv::Scalar(0), cv::FILLED);  // the ring open below
  StamenOptions inside_only;
  inside_only.outside_reach_px = 0;
  const auto strict = FindStamens(img, petals, inside_only);
  ASSERT_TRUE(strict.ok()) << strict.error().message;
  ASSERT_EQ(strict->regions.size(), 1u);  // only b's
  EXPECT_NEAR(strict->regions[0].centroid.x, 160.0, 0.5);
  const auto near = FindStamens(img, petals, StamenOptions{});
  ASSERT_TRUE(near.ok()) << near.error().message;
  ASSERT_EQ(near->regions.size(), 2u);
  EXPECT_NEAR(near->regions[1].centroid.x, 160.0, 0.5);
  EXPECT_NEAR(near->regions[0].centroid.x, 60.0, 0.5);
  EXPECT_NEAR(near->regions[0].centroid.y, 50.0, 0.5);
  EXPECT_NEAR(near->regions[0].area_px, M_PI * 36, 25);
  EXPECT_EQ(cv::countNonZero(near->mask(cv::Rect(88, 0, 20, 100))), 0) << "the leaf is not a stamen";
  StamenOptions bad;
  bad.outside_reach_px = 21;
  EXPECT_FALSE(FindStamens(img, petals, bad).ok());
}

// The outside reach by its definition: the yellow pixels AND the flower mask dilated by the
// reach's ellipse (cv::dilate), for random yellow speckle and masks touching the image border,
// every reach; with no opening and every component kept, that is the whole stamen mask.
TEST(FindStamens, OutsideReachIsTheYellowPixelsInTheDilatedMask) {
  cv::RNG rng(23);
  int kept_outside = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const cv::Size size(70 + trial, 50 + 2 * trial);
    cv::Mat img(size, CV_8UC3, cv::Scalar(70, 105, 80));
    cv::Mat within = cv::Mat::zeros(size, CV_8UC1);
    for (int k = 0; k < 3; ++k) {
      cv::circle(within, {rng.uniform(-10, size.width + 10), rng.uniform(-10, size.height + 10)}, rng.uniform(3, 20),
                 cv::Scalar(255), cv::FILLED);
    }
    cv::Mat speckle(size, CV_8UC1);
    rng.fill(speckle, cv::RNG::UNIFORM, 0, 100);
    img.setTo(cv::Scalar(20, 190, 235), speckle < 30);
    StamenOptions options;
    options.source = StamenSource::kYellowness;
    options.open_radius_px = 0;
    options.min_area_px = 1;
    options.outside_reach_px = trial % 8;
    const auto got = FindStamens(img, within, options);
    ASSERT_TRUE(got.ok()) << got.error().message;
    auto yellowness = ComputeGrey(img, GreyTransform::kYellowness);
    ASSERT_TRUE(yellowness.ok());
    cv::Mat expected = *yellowness > options.min_yellowness;
    if (options.outside_reach_px > 0) {
      const int r = options.outside_reach_px;
      cv::Mat reach;
      cv::dilate(within, reach, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
      expected &= reach;
    } else {
      expected &= within;
    }
    ASSERT_EQ(cv::countNonZero(got->mask != expected), 0) << "trial " << trial;
    kept_outside += cv::countNonZero(expected & ~within);
  }
  EXPECT_GT(kept_outside, 500);  // the reach kept yellow pixels outside the mask
}

}  // namespace
}  // namespace anthesis::vision
