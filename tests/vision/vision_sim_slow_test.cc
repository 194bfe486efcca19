// The 100-scene sweep of the 2D vision on rendered scenes (label slow).
#include <gtest/gtest.h>

#include "tests/vision/sim_sweep.h"

namespace anthesis::cli::testing {
namespace {

// The 100-scene sweep behind the figures (label slow): the segmentation targets and
// detection floors must hold over many varied scenes.
TEST(VisionOnRenderedScenesSlow, HundredCantaloupeScenes) {
  const Sweep s = RunSweep(vision::Species::kCantaloupe, 1, 100);
  EXPECT_GE(s.f1.at("twolevel"), 0.95);
  EXPECT_LT(s.f1.at("otsu"), s.f1.at("twolevel") - 0.2);
  // Session 6 on seeds 1-100: recall 0.934, orientation 43.9 % within 5 deg (the issue's
  // target is 95 %; these are regression floors).
  EXPECT_GE(static_cast<double>(s.matched_targets) / s.targets, 0.92);
  EXPECT_GE(ShareWithin(s.orientation_errors, 5.0), 0.42);
}


}  // namespace
}  // namespace anthesis::cli::testing
