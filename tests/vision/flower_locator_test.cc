// Accuracy floors of 3D flower localisation on a small fixed set of rendered pairs (the 100-
// scene figures are `anthesis bench locate`), and the coarse-to-fine disparity search agreeing
// with one full-range pass.
#include <cmath>
#include <cstdio>
#include <cstring>

#include <gtest/gtest.h>

#include "gui/cli/locate_eval.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"
#include "robot/sim/stereo_views.h"
#include "vision/flower_locator.h"

namespace anthesis::cli {
namespace {

LocateEvalOptions Options(vision::Species species, int scenes, uint64_t first_seed) {
  LocateEvalOptions o;
  o.species = species;
  o.scenes = scenes;
  o.first_seed = first_seed;
  if (species == vision::Species::kChrysanthemum) {
    o.camera = calibration::CameraModel::Ideal(640, 480, 640.0, 319.5, 239.5);
    o.baseline_mm = 48.49;
  }
  return o;
}

TEST(LocateFloors, CantaloupeTwoViewsMeetPaperCsCriterion) {
  auto result = RunLocateEval(Options(vision::Species::kCantaloupe, 6, 200));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_TRUE(result->truth && result->detector);
  const LocateSummary truth = Summarise(*result->truth);
  ASSERT_GE(truth.eligible, 10);
  // The stereo stage alone (true 2D key points): the 5 degrees; its 95 % is measured
  // over 100 scenes by the bench (here one hard flower of 15, half hidden, misses by 0.3 mm).
  EXPECT_GE(truth.success_rate, 0.9);
  EXPECT_LE(truth.median_axis_error_deg, 5.0);
  EXPECT_LE(truth.mean_abs_depth_error_mm, 3.0);
  // With the 2D detector (its key point errors dominate): floors below the measured figures
  // (sessions 4 and 5 with vision-detect-v4: 13 / 15 = 86.7 %, median axis 5.48 deg).
  const LocateSummary detector = Summarise(*result->detector);
  EXPECT_GE(detector.success_rate, 0.8);
  EXPECT_LE(detector.median_axis_error_deg, 6.0);
}

TEST(LocateFloors, ChrysanthemumBinocularDepthAndMatching) {
  auto result = RunLocateEval(Options(vision::Species::kChrysanthemum, 6, 200));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_TRUE(result->truth && result->detector);
  const LocateSummary truth = Summarise(*result->truth, 150.0, 450.0);
  ASSERT_GE(truth.eligible, 15);
  EXPECT_GE(Summarise(*result->truth).matching_rate, 0.95);  // session 5: 38 / 38
  EXPECT_LE(truth.mean_abs_depth_error_mm, 5.0);
  EXPECT_LE(result->truth->false_matches, 1);
  const LocateSummary detector = Summarise(*result->detector, 150.0, 450.0);
  EXPECT_LE(detector.mean_abs_depth_error_mm, 5.0);
  EXPECT_GE(Summarise(*result->detector).matching_rate_detected, 0.9);  // session 5: 93.3 %
  // Over every flower both views see, guided matching included (sessions 4 and 5: 32 / 38 =
  // 84 % on these scenes, 27 / 38 = 71 % with --no-guided), with no false guided match.
  // Session 6 (chrysanthemum split by sized stamen seeds): 34 / 38, and the detectors find 37
  // of the 38 in both views, so guided matching has nothing left to do here (0 guided; it was
  // 5); guided matching itself is tested in guided_locate_test.cc.
  // Session 7 (stamens by yellowness, part-hidden disc rule): 36 / 38.
  // Session 8 (nearby discs of stamenless detections, patch tie-break): 37 / 38.
  EXPECT_GE(Summarise(*result->detector).matching_rate, 0.96);
  EXPECT_LE(result->detector->false_guided_matches, 1);
}

// Runs the same pairs under two sets of matching decisions: `after` must match at least one more
// flower correctly than `before`, with no more false matches.
void ExpectMoreCorrectMatchesWithoutMoreFalseOnes(const LocateEvalOptions& before_options,
                                                  const LocateEvalOptions& after_options) {
  auto before = RunLocateEval(before_options);
  auto after = RunLocateEval(after_options);
  ASSERT_TRUE(before.ok() && after.ok());
  const LocateSummary b = Summarise(*before->detector);
  const LocateSummary a = Summarise(*after->detector);
  ASSERT_EQ(a.eligible, b.eligible);
  std::printf("eligible %d: correct matches %d -> %d, false matches %d -> %d\n", a.eligible, b.correct_matches,
              a.correct_matches, before->detector->false_matches, after->detector->false_matches);
  EXPECT_GE(a.correct_matches, b.correct_matches + 1);
  EXPECT_LE(after->detector->false_matches, before->detector->false_matches);
}

// Session 7's matching decisions against session 6's on the same pairs: stamens by yellowness
// instead of paper H's S-channel FCM (whose top class spreads over shaded petals, moving the
// centroid off the disc) and the part-hidden disc rule beside the centroid epipolar rule.
TEST(LocateFloors, ChrysanthemumYellowStamensAndPartHiddenRuleMatchMoreWithFewerFalseMatches) {
  LocateEvalOptions session6 = Options(vision::Species::kChrysanthemum, 6, 200);
  session6.with_truth_keypoints = false;
  session6.locator.detector.stamen.source = vision::StamenSource::kFcm;
  session6.locator.matching.part_hidden_row_fraction = 0.0;
  session6.locator.stamen_near_stamenless = false;  // session 8's rules off in both
  session6.locator.patch_tie_break = false;
  LocateEvalOptions session7 = session6;
  session7.locator.detector.stamen.source = vision::StamenSource::kYellowness;
  session7.locator.matching.part_hidden_row_fraction = vision::FeatureMatchOptions{}.part_hidden_row_fraction;
  // Measured (session 7): 34 -> 36 of 38 correct, false matches 0 -> 0.
  ExpectMoreCorrectMatchesWithoutMoreFalseOnes(session6, session7);
}

// Session 8's matching decisions against session 7's on the same pairs: a stamenless detection
// takes the free yellow disc beside it, and centroid ties are broken by the stamen's patch.
TEST(LocateFloors, ChrysanthemumNearbyDiscsAndPatchTieBreakMatchMoreWithoutMoreFalseMatches) {
  LocateEvalOptions session7 = Options(vision::Species::kChrysanthemum, 6, 200);
  session7.with_truth_keypoints = false;
  session7.locator.stamen_near_stamenless = false;
  session7.locator.patch_tie_break = false;
  LocateEvalOptions session8 = session7;
  session8.locator.stamen_near_stamenless = true;
  session8.locator.patch_tie_break = true;
  // Measured (session 8): 36 -> 37 of 38 correct, false matches 0 -> 0.
  ExpectMoreCorrectMatchesWithoutMoreFalseOnes(session7, session8);
}

// The two-view call with detection (the second view rectified whole beside the detection, the
// first only around the flowers found) and the stereo stage on its detections (both views only
// around the flowers): the same disparity map, bit for bit, and the same flowers; on the bench's
// distorted camera and on an ideal one moved along x (no remapping).
TEST(LocateTwoView, OneCallAndStereoStageGiveTheSameDisparitiesAndFlowers) {
  for (const bool ideal : {false, true}) {
    const calibration::CameraModel camera =
        ideal ? calibration::CameraModel::Ideal(640, 480, 833.0, 319.5, 239.5) : calibration::CameraModel::PaperC();
    robot::sim::SceneOptions scene = robot::sim::SceneOptions::ForSpecies(vision::Species::kCantaloupe);
    scene.camera = camera;
    auto renderer = robot::sim::SceneRenderer::Create(camera, robot::sim::RenderOptions{});
    ASSERT_TRUE(renderer.ok());
    const Eigen::Vector3d motion(30.0, 0.0, 0.0);
    auto stereo = vision::RectifiedStereo::FromMotion(camera, motion);
    ASSERT_TRUE(stereo.ok());
    ASSERT_EQ(stereo->identity(), ideal);
    vision::LocatorOptions lo;
    lo.detector.species = vision::Species::kCantaloupe;
    lo.min_depth_mm = 0.7 * scene.depth_min_mm;
    lo.max_depth_mm = 1.3 * scene.depth_max_mm;
    auto locator = vision::FlowerLocator::Create(*stereo, lo);
    ASSERT_TRUE(locator.ok());
    int located = 0;
    for (uint64_t seed = 2001; seed <= 2003; ++seed) {
      auto world = robot::sim::GenerateWorld(scene, seed);
      ASSERT_TRUE(world.ok());
      const Rigid3 pose = world->framing_camera_from_world;
      auto pair = robot::sim::RenderGantryPair(*renderer, *world, pose, pose.rotation.inverse() * motion);
      ASSERT_TRUE(pair.ok());
      vision::DetectionResult detections;
      auto one_call = locator->LocateTwoView(pair->first.image, pair->second.image, &detections);
      auto stage = locator->LocateTwoView(pair->first.image, pair->second.image, detections);
      ASSERT_TRUE(one_call.ok() && stage.ok());
      const cv::Mat& a = one_call->rectified_disparity;
      const cv::Mat& b = stage->rectified_disparity;
      ASSERT_EQ(a.size(), b.size());
      ASSERT_EQ(a.type(), CV_32FC1);
      for (int y = 0; y < a.rows; ++y) {
        ASSERT_EQ(std::memcmp(a.ptr(y), b.ptr(y), a.cols * sizeof(float)), 0) << "seed " << seed << " row " << y;
      }
      ASSERT_EQ(one_call->flowers.size(), stage->flowers.size());
      for (size_t i = 0; i < stage->flowers.size(); ++i) {
        const vision::LocatedFlower& p = one_call->flowers[i];
        const vision::LocatedFlower& q = stage->flowers[i];
        EXPECT_EQ(p.status, q.status);
        EXPECT_EQ(p.reason, q.reason);
        if (q.status != vision::LocateStatus::kLocated) continue;
        ++located;
        EXPECT_EQ(p.disparity_px, q.disparity_px);
        EXPECT_EQ(p.pistil_mm, q.pistil_mm);
        EXPECT_EQ(p.growth_axis, q.growth_axis);
      }
    }
    EXPECT_GE(located, 5) << (ideal ? "ideal camera" : "distorted camera");
  }
}

// Coarse to fine searches a window around each flower's half-size disparity: on rendered pairs
// it must find the same pistil depths as one pass over the whole working range.
TEST(LocateCoarseToFine, AgreesWithTheFullRangeSearch) {
  LocateEvalOptions fast = Options(vision::Species::kCantaloupe, 3, 300);
  fast.with_detector = false;
  LocateEvalOptions full = fast;
  full.locator.coarse_window_px = 0;
  auto a = RunLocateEval(fast);
  auto b = RunLocateEval(full);
  ASSERT_TRUE(a.ok() && b.ok());
  const auto& fa = a->truth->flowers;
  const auto& fb = b->truth->flowers;
  ASSERT_EQ(fa.size(), fb.size());
  int compared = 0;
  int same = 0;
  int successes_fast = 0;
  int successes_full = 0;
  for (size_t i = 0; i < fa.size(); ++i) {
    if (!fa[i].eligible) continue;
    EXPECT_EQ(fa[i].status, fb[i].status) << "flower " << i;
    successes_fast += fa[i].success ? 1 : 0;
    successes_full += fb[i].success ? 1 : 0;
    if (fa[i].status != vision::LocateStatus::kLocated || fb[i].status != vision::LocateStatus::kLocated) continue;
    ++compared;
    same += std::abs(fa[i].error_mm.z() - fb[i].error_mm.z()) < 1.0 ? 1 : 0;
  }
  EXPECT_GE(compared, 5);
  // SGM over a narrower range settles a few hard pixels differently; depths agree otherwise.
  EXPECT_GE(same, compared - 1);
  EXPECT_GE(successes_fast, successes_full);
}

}  // namespace
}  // namespace anthesis::cli
