#include "vision/stigma_sphere.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/vision/synthetic_flowers.h"

namespace anthesis::vision {
namespace {

using testing::FillEllipse;

// A half-lit stigma sphere: a disc (r = 7 px at (52, 50)) whose upper half is brighter than
// the petals and whose lower half is dark, above its cast shadow on the cup: a broad, soft,
// less dark patch (13 x 5 px at (52, 58)) that the dark half joins. A starts in the shadow.
cv::Mat HalfLitStigma(cv::Mat* mask) {
  cv::Mat img(100, 100, CV_8UC3, testing::kLeafGreen());
  FillEllipse(img, {50, 50}, 36, 36, 0, testing::kPetalYellow());
  cv::Mat shadow = img.clone();
  FillEllipse(shadow, {52, 58}, 13, 5, 0, cv::Scalar(35, 150, 175));
  cv::GaussianBlur(shadow, img, cv::Size(), 1.5);
  cv::Mat sphere = cv::Mat::zeros(img.size(), CV_8UC1);
  FillEllipse(sphere, {52, 50}, 7, 7, 0, cv::Scalar(255));
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      if (sphere.at<uint8_t>(y, x) == 0) continue;
      // Lit side: brighter than the petals; shaded side: the pistil's dark colour.
      const cv::Scalar c = y < 50 ? cv::Scalar(150, 235, 250) : testing::kPistilDark();
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]),
                                          static_cast<uint8_t>(c[2]));
    }
  }
  *mask = cv::Mat::zeros(100, 100, CV_8UC1);
  FillEllipse(*mask, {50, 50}, 36, 36, 0, cv::Scalar(255));
  return img;
}

TEST(FindStigmaSphere, MovesAFromTheShadowToTheSphereOutlineCentre) {
  cv::Mat mask;
  const cv::Mat img = HalfLitStigma(&mask);
  const cv::Rect roi(13, 13, 75, 75);
  // This crisp synthetic shadow has a rounder outline than a rendered one: the circle about the
  // start scores about 0.44 of the sphere's, so the gain asked is 2 here (3 by default).
  StigmaSphereOptions options;
  options.min_gain = 2.0;
  const auto sphere = FindStigmaSphere(img, mask(roi).clone(), roi, {52.0, 58.0}, 36.0, options);
  ASSERT_TRUE(sphere.ok()) << sphere.error().message;
  EXPECT_TRUE(sphere->moved);
  EXPECT_NEAR(sphere->centre.x, 52.0, 1.0);
  EXPECT_NEAR(sphere->centre.y, 50.0, 1.0);
  EXPECT_NEAR(sphere->radius_px, 7.0, 1.5);
  EXPECT_GT(sphere->score, sphere->start_score);
}

// Session 10: with the petal-tip centre B as a prior, a circle nearer B than A needs only
// toward_centre_gain x the start's score; one farther from B still needs min_gain.
TEST(FindStigmaSphere, ACircleTowardsTheRingCentreNeedsLessGain) {
  cv::Mat mask;
  const cv::Mat img = HalfLitStigma(&mask);
  const cv::Rect roi(13, 13, 75, 75);
  const cv::Point2d start(52.0, 58.0);  // in the shadow below the sphere
  StigmaSphereOptions options;          // min_gain 3: more than this sphere's ~2.3x
  const auto alone = FindStigmaSphere(img, mask(roi).clone(), roi, start, 36.0, options);
  ASSERT_TRUE(alone.ok()) << alone.error().message;
  EXPECT_FALSE(alone->moved) << "without a ring centre the default gain keeps A";
  const PistilPrior ring_at_sphere{{52.5, 49.0}, 20.0};
  const auto toward = FindStigmaSphere(img, mask(roi).clone(), roi, start, 36.0, options, ring_at_sphere);
  ASSERT_TRUE(toward.ok());
  EXPECT_TRUE(toward->moved);
  EXPECT_NEAR(toward->centre.x, 52.0, 1.0);
  EXPECT_NEAR(toward->centre.y, 50.0, 1.0);
  EXPECT_GE(toward->score, options.toward_centre_gain * toward->start_score);
  EXPECT_LT(toward->score, options.min_gain * toward->start_score) << "the lower gain decided it";
  // The ring centre on the shadow's far side: the sphere is farther from it than A, no move.
  const PistilPrior ring_below{{52.0, 66.0}, 30.0};
  const auto away = FindStigmaSphere(img, mask(roi).clone(), roi, start, 36.0, options, ring_below);
  ASSERT_TRUE(away.ok());
  EXPECT_FALSE(away->moved);
  // toward_centre_gain = min_gain turns the rule off.
  options.toward_centre_gain = options.min_gain;
  const auto off = FindStigmaSphere(img, mask(roi).clone(), roi, start, 36.0, options, ring_at_sphere);
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(off->moved);
}

TEST(FindStigmaSphere, LeavesAGoodAWhereItIs) {
  cv::Mat mask;
  const cv::Mat img = HalfLitStigma(&mask);
  const cv::Rect roi(13, 13, 75, 75);
  const auto sphere = FindStigmaSphere(img, mask(roi).clone(), roi, {52.3, 49.8}, 36.0, StigmaSphereOptions{});
  ASSERT_TRUE(sphere.ok());
  EXPECT_FALSE(sphere->moved);
  EXPECT_EQ(sphere->centre, cv::Point2d(52.3, 49.8));
}

TEST(FindStigmaSphere, RejectsBadInput) {
  cv::Mat img(50, 50, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::Mat mask(10, 10, CV_8UC1, cv::Scalar(255));
  EXPECT_FALSE(FindStigmaSphere(img, mask, cv::Rect(45, 45, 10, 10), {50, 50}, 5.0, {}).ok());  // outside
  EXPECT_FALSE(FindStigmaSphere(img, mask, cv::Rect(0, 0, 12, 10), {5, 5}, 5.0, {}).ok());      // size mismatch
  StigmaSphereOptions bad;
  bad.max_radius_fraction = 0.05;  // below the minimum
  EXPECT_FALSE(FindStigmaSphere(img, mask, cv::Rect(0, 0, 10, 10), {5, 5}, 5.0, bad).ok());
  bad = {};
  bad.toward_centre_gain = 0.5;  // a gain below 1
  EXPECT_FALSE(FindStigmaSphere(img, mask, cv::Rect(0, 0, 10, 10), {5, 5}, 5.0, bad).ok());
  bad = {};
  bad.toward_centre_fraction = -0.1;
  EXPECT_FALSE(FindStigmaSphere(img, mask, cv::Rect(0, 0, 10, 10), {5, 5}, 5.0, bad).ok());
  // No scale: A is returned unchanged.
  const auto none = FindStigmaSphere(img, mask, cv::Rect(0, 0, 10, 10), {5, 5}, 0.0, {});
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->moved);
}

}  // namespace
}  // namespace anthesis::vision
