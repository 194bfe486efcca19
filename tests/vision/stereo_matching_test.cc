#include "vision/stereo_matching.h"

#include <random>

#include <gtest/gtest.h>

#include "vision/triangulation.h"

namespace anthesis::vision {
namespace {

StereoFeature F(double x, double y, double area = 0.0) { return StereoFeature{Eigen::Vector2d(x, y), area}; }

TEST(DisparityGradient, FollowsEquationEightOnOneRow) {
  // Same disparity: no gradient.
  EXPECT_DOUBLE_EQ(DisparityGradient({100, 50}, {60, 50}, {140, 50}, {100, 50}), 0.0);
  // 2 (dxl - dxr) / (dxl + dxr): dxl = -40, dxr = -30 -> 2 * 10 / 70.
  EXPECT_NEAR(DisparityGradient({100, 50}, {60, 50}, {140, 50}, {90, 50}), 20.0 / 70.0, 1e-12);
  // Off the row, the separation grows with the vertical offset (eq 6 with the sign fixed).
  const double dy = DisparityGradient({100, 50}, {60, 50}, {140, 80}, {90, 80});
  EXPECT_NEAR(dy, 10.0 / std::sqrt(35.0 * 35.0 + 30.0 * 30.0), 1e-12);
  // Symmetric in A and B.
  EXPECT_DOUBLE_EQ(DisparityGradient({140, 80}, {90, 80}, {100, 50}, {60, 50}), dy);
}

TEST(FeatureMatching, MatchesUnderTheEpipolarConstraint) {
  const std::vector<StereoFeature> left = {F(300, 100), F(200, 250), F(420, 400)};
  const std::vector<StereoFeature> right = {F(150, 250.8), F(380, 399.3), F(260, 100.4)};
  const auto result = MatchStereoFeatures(left, right);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->matched, 3);
  EXPECT_EQ(result->left[0].right, 2);
  EXPECT_EQ(result->left[1].right, 0);
  EXPECT_EQ(result->left[2].right, 1);
  EXPECT_NEAR(result->left[1].disparity_px, 50.0, 1e-12);
  EXPECT_NEAR(result->left[1].epipolar_error_px, -0.8, 1e-12);
  EXPECT_EQ(result->right_match, (std::vector<int>{1, 2, 0}));
}

TEST(FeatureMatching, RejectsASwapThatViolatesTheDisparityGradient) {
  // Two flowers on one row at about the same depth (disparity 40). Both pairings pass the
  // epipolar and range checks; the swapped one has tau = 2 |(-40) - 40| / |(-40) + 40| = inf.
  const std::vector<StereoFeature> left = {F(100, 50), F(140, 50.5)};
  const std::vector<StereoFeature> right = {F(60, 50.2), F(100, 50.1)};
  FeatureMatchOptions options;
  options.min_disparity_px = 0.0;
  options.max_disparity_px = 100.0;
  const auto result = MatchStereoFeatures(left, right, options);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->matched, 2);
  EXPECT_EQ(result->left[0].right, 0);
  EXPECT_EQ(result->left[1].right, 1);
  // The swap itself breaks the limit.
  EXPECT_GT(DisparityGradient(left[0].centroid_px, right[1].centroid_px, left[1].centroid_px, right[0].centroid_px),
            1.0);
}

TEST(FeatureMatching, SwapWithDifferentDepthsStillResolves) {
  // Near flower (d = 90) and far flower (d = 50) a little apart on one row.
  const std::vector<StereoFeature> left = {F(300, 200), F(360, 201)};
  const std::vector<StereoFeature> right = {F(210, 200.3), F(310, 200.6)};
  FeatureMatchOptions options;
  options.min_disparity_px = 20.0;
  options.max_disparity_px = 120.0;
  const auto result = MatchStereoFeatures(left, right, options);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->matched, 2);
  EXPECT_EQ(result->left[0].right, 0);
  EXPECT_EQ(result->left[1].right, 1);
}

// A stamen disc whose centroid's row is known with its top and bottom edge rows.
StereoFeature Disc(double x, double y, double area, double top, double bottom) {
  StereoFeature f = F(x, y, area);
  f.top_px = top;
  f.bottom_px = bottom;
  return f;
}

// Dev seed 3048's pair: a near flower A (d 169) and a far one B (d 104) on one row; a petal
// hides the bottom of B's disc in the left view, lifting its centroid 3 px off the line, but
// its top edge stays on it. Without the part-hidden rule B's true partner is no candidate, and
// taking the most pairs makes the swap (A -> B', B -> A', breaking the disparity gradient).
TEST(FeatureMatching, APartHiddenDiscKeepsItsUnhiddenEdgeOnTheLine) {
  const std::vector<StereoFeature> left = {Disc(483.5, 68.8, 680, 54, 84), Disc(547.2, 67.2, 73, 63, 71)};
  const std::vector<StereoFeature> right = {Disc(314.3, 68.8, 727, 54, 84), Disc(443.3, 70.2, 153, 63.5, 77)};
  FeatureMatchOptions options;
  options.min_disparity_px = 30.0;
  options.max_disparity_px = 300.0;
  FeatureMatchOptions centroid_only = options;
  centroid_only.part_hidden_row_fraction = 0.0;
  const auto paper = MatchStereoFeatures(left, right, centroid_only);
  ASSERT_TRUE(paper.ok());
  ASSERT_EQ(paper->matched, 2);
  EXPECT_EQ(paper->left[0].right, 1) << "the swap the centroid rule alone makes";
  const auto result = MatchStereoFeatures(left, right, options);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->matched, 2);
  EXPECT_EQ(result->left[0].right, 0);
  EXPECT_EQ(result->left[1].right, 1);
  EXPECT_NEAR(result->left[1].epipolar_error_px, -3.0, 1e-9);
  // Neither edge on the line (the disc is only somewhere near): no candidate.
  std::vector<StereoFeature> moved = right;
  moved[1] = Disc(443.3, 70.2, 153, 66, 77);
  const auto apart = MatchStereoFeatures({left[1]}, {moved[1]}, options);
  ASSERT_TRUE(apart.ok());
  EXPECT_EQ(apart->left[0].status, MatchStatus::kUnmatched);
  // Top edges on one line but the centroids farther apart than the larger disc's radius
  // (153 px: 7.0 px; a sliver at the top of the disc): no candidate.
  const auto far = MatchStereoFeatures({Disc(547.2, 62.8, 20, 62, 64)}, {right[1]}, options);
  ASSERT_TRUE(far.ok());
  EXPECT_EQ(far->left[0].status, MatchStatus::kUnmatched);
  // Without edge rows (NaN) or areas the centroid rule alone decides.
  const auto no_rows = MatchStereoFeatures({F(547.2, 67.2, 73)}, {F(443.3, 70.2, 153)}, options);
  ASSERT_TRUE(no_rows.ok());
  EXPECT_EQ(no_rows->left[0].status, MatchStatus::kUnmatched);
  FeatureMatchOptions bad = options;
  bad.part_hidden_row_fraction = -1.0;
  EXPECT_FALSE(MatchStereoFeatures(left, right, bad).ok());
  std::vector<StereoFeature> infinite = left;
  infinite[0].top_px = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(MatchStereoFeatures(infinite, right, options).ok());
}

TEST(FeatureMatching, ReportsAmbiguousAndUnmatchedInsteadOfGuessing) {
  // One left flower, two right candidates on its row (the second flower is hidden on the left).
  const std::vector<StereoFeature> left = {F(300, 100), F(500, 300)};
  const std::vector<StereoFeature> right = {F(250, 100.5), F(230, 99.6)};
  const auto result = MatchStereoFeatures(left, right);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->left[0].status, MatchStatus::kAmbiguous);
  EXPECT_EQ(result->left[0].candidates, (std::vector<int>{0, 1}));
  EXPECT_EQ(result->left[1].status, MatchStatus::kUnmatched);
  EXPECT_FALSE(result->left[1].reason.empty());
  EXPECT_EQ(result->matched, 0);
  EXPECT_EQ(result->ambiguous, 1);
  EXPECT_EQ(result->unmatched, 1);
  EXPECT_EQ(result->right_match, (std::vector<int>{-1, -1}));

  // Two left flowers competing for the only right one: both ambiguous.
  const auto competing = MatchStereoFeatures({F(300, 100), F(320, 100.4)}, {F(250, 100.2)});
  ASSERT_TRUE(competing.ok());
  EXPECT_EQ(competing->ambiguous, 2);
}

TEST(FeatureMatching, AreaRatioSeparatesCandidates) {
  const std::vector<StereoFeature> left = {F(300, 100, 400)};
  const std::vector<StereoFeature> right = {F(250, 100.5, 100), F(230, 99.6, 420)};
  FeatureMatchOptions options;
  options.max_area_ratio = 1.5;
  const auto result = MatchStereoFeatures(left, right, options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->left[0].status, MatchStatus::kMatched);
  EXPECT_EQ(result->left[0].right, 1);
}

TEST(FeatureMatching, RandomFlowerFieldsMatchAndTriangulate) {
  // Flowers at 150-600 mm before a 48.49 mm binocular rig, centroids with 0.3 px noise.
  const RectifiedRig rig{600.0, 334.0, 324.0, 48.49};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(-200.0, 200.0);
  std::uniform_real_distribution<double> z(150.0, 600.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  FeatureMatchOptions options;
  options.min_disparity_px = DisparityFromDepth(rig, 650.0);
  options.max_disparity_px = DisparityFromDepth(rig, 140.0);
  int matched = 0;
  int wrong = 0;
  int total = 0;
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<Eigen::Vector3d> flowers;
    std::vector<StereoFeature> left;
    std::vector<StereoFeature> right;
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d p(x(rng), x(rng), z(rng));
      const auto seen = *ProjectRectified(rig, p);
      left.push_back(F(seen.left_px.x() + noise(rng), seen.left_px.y() + noise(rng)));
      right.push_back(F(seen.left_px.x() - seen.disparity_px + noise(rng), seen.left_px.y() + noise(rng)));
      flowers.push_back(p);
    }
    std::shuffle(right.begin(), right.end(), rng);  // right order is unrelated to the left
    const auto result = MatchStereoFeatures(left, right, options);
    ASSERT_TRUE(result.ok());
    for (size_t i = 0; i < left.size(); ++i) {
      ++total;
      const FeatureMatch& m = result->left[i];
      if (m.status != MatchStatus::kMatched) continue;
      const auto p = TriangulateRectified(rig, left[i].centroid_px, right[m.right].centroid_px);
      ASSERT_TRUE(p.ok());
      if ((*p - flowers[i]).norm() < 0.05 * flowers[i].z()) {
        ++matched;
      } else {
        ++wrong;
      }
    }
  }
  EXPECT_GT(static_cast<double>(matched) / total, 0.9);
  EXPECT_LT(static_cast<double>(wrong) / total, 0.02);
}

TEST(FeatureMatching, BadInputsAreErrors) {
  FeatureMatchOptions options;
  options.max_disparity_px = 0.1;
  options.min_disparity_px = 1.0;
  EXPECT_FALSE(MatchStereoFeatures({}, {}, options).ok());
  EXPECT_FALSE(MatchStereoFeatures({F(std::nan(""), 1)}, {F(1, 1)}).ok());
  const auto empty = MatchStereoFeatures({}, {F(1, 1)});
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->matched, 0);
}

}  // namespace
}  // namespace anthesis::vision
