// A binocular view pair off-screen on the simulated harvester (paper H): chrysanthemums located
// by the product's locator, their pistils in the gantry frame against the simulated world's
// truth (the same world the station renders), and the depth view's pixels.
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "gui/app/sim_world.h"
#include "robot/rig_profile.h"
#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

TEST(GuiBinocular, ChrysanthemumsLocatedWithinBoundsOfTheTruthAndTheDepthView) {
  ANTHESIS_REQUIRE_XVFB();
  const std::filesystem::path rig = SourceDir() / "resources" / "rigs" / "harvester.yaml";
  const StationRun run = RunOffscreen(GuiScript("binocular.script"), "binocular", "--rig " + rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto dump = ReadJson(run.out_dir / "pair.json");
  const auto& pair = dump["pair"];
  ASSERT_EQ(pair["phase"], "done");
  EXPECT_TRUE(pair["binocular"].get<bool>());
  EXPECT_NEAR(pair["baseline_mm"].get<double>(), 48.49, 0.5);

  // The truth: the world the station generated for this rig, species and seed.
  auto profile = robot::LoadRigProfile(rig);
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  const int seed = dump["settings"]["sim.seed"].get<int>();
  auto world = gui::GenerateSimWorld(*profile, profile->cameras[0], vision::Species::kChrysanthemum, static_cast<uint64_t>(seed));
  ASSERT_TRUE(world.ok()) << world.error().message;
  const Rigid3 gantry_from_camera = gui::GantryFromCamera(profile->cameras[0], gui::AxisPositions{});

  int located = 0;
  double worst_depth_error = 0.0, worst_lateral_error = 0.0;
  for (const auto& f : pair["flowers"]) {
    if (!f["located"].get<bool>()) continue;
    ++located;
    const Eigen::Vector3d p(f["pistil_mm"][0].get<double>(), f["pistil_mm"][1].get<double>(), f["pistil_mm"][2].get<double>());
    double best = 1e9;
    Eigen::Vector3d nearest;
    for (const auto& truth : world->world->flowers) {
      const Eigen::Vector3d t = world->gantry_from_world * truth.pistil_in_world;
      if ((t - p).norm() < best) {
        best = (t - p).norm();
        nearest = t;
      }
    }
    // Depth along the camera's axis and the lateral position, against the nearest true pistil.
    const Eigen::Vector3d in_camera = gantry_from_camera.Inverse() * p;
    const Eigen::Vector3d truth_in_camera = gantry_from_camera.Inverse() * nearest;
    EXPECT_NEAR(in_camera.z(), truth_in_camera.z(), 0.03 * truth_in_camera.z()) << f.dump();
    EXPECT_LT((in_camera - truth_in_camera).head<2>().norm(), 10.0) << f.dump();
    EXPECT_NEAR(f["depth_mm"].get<double>(), in_camera.z(), 1e-6);
    worst_depth_error = std::max(worst_depth_error, std::abs(in_camera.z() - truth_in_camera.z()));
    worst_lateral_error = std::max(worst_lateral_error, (in_camera - truth_in_camera).head<2>().norm());
  }
  std::printf("binocular pair: %d flowers located, worst depth error %.2f mm, worst lateral error %.2f mm\n", located,
              worst_depth_error, worst_lateral_error);
  EXPECT_GE(located, 2) << pair.dump();

  // The depth view beside the camera image: a colour disparity map with valid (non-black) pixels.
  const cv::Mat png = ReadPng(run.out_dir / "pair.png");
  const cv::Mat depth = Crop(png, dump["ui"]["camera"]["depth_rect"]);
  ASSERT_GT(depth.cols * depth.rows, 80 * 60);
  EXPECT_GT(3.0 * Contrast(depth), 40.0);  // summed per-channel std dev
  EXPECT_GT(LitPixels(depth, 30), depth.cols * depth.rows / 4) << "the depth view is mostly black";
  EXPECT_GT(pair["density"].get<double>(), 0.3);
}

}  // namespace
}  // namespace anthesis::testing
