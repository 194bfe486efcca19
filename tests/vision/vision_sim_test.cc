// Accuracy floors of the 2D vision on a small fixed set of rendered scenes (robot/sim). The
// floors are regression guards at the level measured when they were written; the issue's
// targets and the measured figures are in docs/vision-2d.md (`anthesis bench vision`).
#include <gtest/gtest.h>

#include "tests/vision/sim_sweep.h"

namespace anthesis::cli::testing {
namespace {

TEST(VisionOnRenderedScenes, CantaloupeFloors) {
  const Sweep s = RunSweep(vision::Species::kCantaloupe, 1, 12);
  // Paper C's two-level threshold on our yellowness image; Otsu on grey comes out far worse.
  // (Measured on these 12 scenes, session 6: twolevel 0.967, best 0.958, otsu 0.378; the
  // issue's 0.95 target is over 100+ scenes, checked by the slow sweep.)
  EXPECT_GE(s.f1.at("twolevel"), 0.95);
  EXPECT_LT(s.f1.at("otsu"), s.f1.at("twolevel") - 0.2);
  EXPECT_GE(s.f1.at("best"), 0.945);
  ASSERT_GT(s.targets, 15);
  // Recall 38/40, precision 48/54 (session 6); 39/40, 49/56 with session 8's cantaloupe splits.
  EXPECT_GE(static_cast<double>(s.matched_targets) / s.targets, 0.95);
  EXPECT_GE(static_cast<double>(s.matched_detections) / s.detections, 0.86);
  EXPECT_LE(Median(s.pistil_errors), 0.3);  // 0.18 px
  // Regression floors for the orientation (below the 95 % target; see docs/vision-2d.md).
  // Measured on these 12 scenes (session 6): growth axis 42.1 % within 5 deg, median 6.3 deg;
  // paper C's arrow 28.9 %, median 17.6 deg; monocular 3D axis median 6.0 deg. Session 11
  // (main 9e2952f and the 12 deg anchored grid alike): 43.6 %, median 5.76 deg; paper C 28.2 %;
  // 3D axis median 5.02 (main) / 5.10 deg.
  EXPECT_GE(ShareWithin(s.orientation_errors, 5.0), 0.42);
  EXPECT_LE(Median(s.orientation_errors), 6.0);
  EXPECT_GE(ShareWithin(s.orientation_errors, 5.0), ShareWithin(s.paper_orientation_errors, 5.0) + 0.1);
  EXPECT_LE(Median(s.axis_3d_errors), 5.5);
}

TEST(VisionOnRenderedScenes, ChrysanthemumFloors) {
  const Sweep s = RunSweep(vision::Species::kChrysanthemum, 1, 4);
  EXPECT_GE(s.f1.at("best"), 0.9);
  EXPECT_GT(s.f1.at("best"), s.f1.at("fcm"));
  ASSERT_GT(s.targets, 15);
  // Session 6 (split by sized stamen seeds): recall 33 / 33 (was 29 / 33), precision 42 / 56.
  EXPECT_GE(static_cast<double>(s.matched_targets) / s.targets, 0.95);
  EXPECT_GE(static_cast<double>(s.matched_detections) / s.detections, 0.72);
  EXPECT_LE(Median(s.stamen_errors), 1.0);
}

}  // namespace
}  // namespace anthesis::cli::testing
