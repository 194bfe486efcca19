#include "vision/stamen.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace anthesis::vision
