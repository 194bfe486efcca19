#include "vision/guided_matching.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace anthesis::vision {
namespace {

// A textured "flower centre": a yellow disc with a darker ring and a few random spots.
void DrawCentre(cv::Mat& image, cv::Point2d c, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  const cv::Point p(static_cast<int>(std::lround(c.x * 16)), static_cast<int>(std::lround(c.y * 16)));
  cv::circle(image, p, 9 * 16, cv::Scalar(40, 200, 230), cv::FILLED, cv::LINE_AA, 4);
  cv::circle(image, p, 5 * 16, cv::Scalar(20, 90, 140), cv::FILLED, cv::LINE_AA, 4);
  for (int k = 0; k < 6; ++k) {
    const cv::Point q(static_cast<int>(std::lround((c.x + u(rng)) * 16)), static_cast<int>(std::lround((c.y + u(rng)) * 16)));
    cv::circle(image, q, 2 * 16, cv::Scalar(10, 60, 90), cv::FILLED, cv::LINE_AA, 4);
  }
}

cv::Mat Background(uint32_t seed) {
  cv::Mat image(240, 400, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, cv::Scalar(30, 70, 30), cv::Scalar(70, 140, 70));
  cv::GaussianBlur(image, image, cv::Size(5, 5), 1.5);
  return image;
}

TEST(GuidedMatching, FindsTheFeatureAlongTheEpipolarLineToSubpixel) {
  cv::Mat left = Background(1);
  cv::Mat right = Background(2);  // a different background: only the centre matches
  DrawCentre(left, {250.0, 120.0}, 7);
  DrawCentre(right, {250.0 - 63.4, 120.0}, 7);
  const auto m = GuidedEpipolarMatch(left, right, {250.0, 120.0}, 9.0, 20.0, 120.0, EpipolarDirection::kLeftToRight);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->status, MatchStatus::kMatched) << m->reason;
  EXPECT_NEAR(m->disparity_px, 63.4, 0.3);
  EXPECT_NEAR(m->other_px.x(), 250.0 - 63.4, 0.3);
  EXPECT_NEAR(m->other_px.y(), 120.0, 0.5);
  EXPECT_GT(m->score, 0.9);

  // The other way: the feature is in the right view, its partner to its right in the left.
  const auto back = GuidedEpipolarMatch(right, left, {250.0 - 63.4, 120.0}, 9.0, 20.0, 120.0,
                                        EpipolarDirection::kRightToLeft);
  ASSERT_TRUE(back.ok());
  ASSERT_EQ(back->status, MatchStatus::kMatched) << back->reason;
  EXPECT_NEAR(back->disparity_px, 63.4, 0.3);
}

TEST(GuidedMatching, ToleratesASmallRowOffset) {
  cv::Mat left = Background(3);
  cv::Mat right = Background(4);
  DrawCentre(left, {200.0, 100.0}, 9);
  DrawCentre(right, {150.0, 101.0}, 9);
  const auto m = GuidedEpipolarMatch(left, right, {200.0, 100.0}, 9.0, 10.0, 100.0, EpipolarDirection::kLeftToRight);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(m->status, MatchStatus::kMatched) << m->reason;
  EXPECT_NEAR(m->disparity_px, 50.0, 0.3);
  EXPECT_NEAR(m->other_px.y(), 101.0, 0.5);
}

TEST(GuidedMatching, TwoEqualCandidatesAreAmbiguous) {
  // Two identical centres on the line in the right view: which is the partner is unknown.
  cv::Mat left = Background(5);
  cv::Mat right = Background(6);
  DrawCentre(left, {300.0, 120.0}, 11);
  DrawCentre(right, {240.0, 120.0}, 11);
  DrawCentre(right, {190.0, 120.0}, 11);
  const auto m = GuidedEpipolarMatch(left, right, {300.0, 120.0}, 9.0, 20.0, 150.0, EpipolarDirection::kLeftToRight);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->status, MatchStatus::kAmbiguous);
  EXPECT_GT(m->second_score, 0.8);
  EXPECT_FALSE(m->reason.empty());
}

TEST(GuidedMatching, NothingThereIsUnmatched) {
  // The right view does not show the centre (hidden, or outside the searched range).
  cv::Mat left = Background(7);
  cv::Mat right = Background(8);
  DrawCentre(left, {300.0, 120.0}, 13);
  DrawCentre(right, {100.0, 120.0}, 13);  // disparity 200: outside 20..150
  const auto m = GuidedEpipolarMatch(left, right, {300.0, 120.0}, 9.0, 20.0, 150.0, EpipolarDirection::kLeftToRight);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->status, MatchStatus::kUnmatched);
  EXPECT_LT(m->score, 0.8);
}

TEST(GuidedMatching, FlatPatchOrBorderIsUnmatchedAndBadInputIsAnError) {
  const cv::Mat flat(240, 400, CV_8UC3, cv::Scalar(50, 100, 50));
  auto m = GuidedEpipolarMatch(flat, flat, {200.0, 120.0}, 9.0, 10.0, 100.0, EpipolarDirection::kLeftToRight);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->status, MatchStatus::kUnmatched);
  EXPECT_NE(m->reason.find("texture"), std::string::npos);
  const cv::Mat left = Background(9);
  m = GuidedEpipolarMatch(left, left, {2.0, 120.0}, 9.0, 10.0, 100.0, EpipolarDirection::kLeftToRight);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->status, MatchStatus::kUnmatched);

  EXPECT_FALSE(GuidedEpipolarMatch(left, cv::Mat(), {200.0, 120.0}, 9.0, 10.0, 100.0, EpipolarDirection::kLeftToRight).ok());
  EXPECT_FALSE(GuidedEpipolarMatch(left, left(cv::Rect(0, 0, 100, 100)).clone(), {50.0, 50.0}, 9.0, 10.0, 100.0,
                                   EpipolarDirection::kLeftToRight)
                   .ok());
  EXPECT_FALSE(GuidedEpipolarMatch(left, left, {std::nan(""), 120.0}, 9.0, 10.0, 100.0, EpipolarDirection::kLeftToRight).ok());
  EXPECT_FALSE(GuidedEpipolarMatch(left, left, {200.0, 120.0}, 9.0, 50.0, 10.0, EpipolarDirection::kLeftToRight).ok());
  GuidedMatchOptions bad;
  bad.min_score = 1.5;
  EXPECT_FALSE(GuidedEpipolarMatch(left, left, {200.0, 120.0}, 9.0, 10.0, 100.0, EpipolarDirection::kLeftToRight, bad).ok());
}

}  // namespace
}  // namespace anthesis::vision
