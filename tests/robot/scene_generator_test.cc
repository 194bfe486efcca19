#include "robot/sim/scene_generator.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

namespace anthesis::robot::sim {
namespace {

using vision::Species;

TEST(SceneGenerator, SameSeedGivesTheSameWorld) {
  for (Species species : {Species::kCantaloupe, Species::kChrysanthemum}) {
    const SceneOptions options = SceneOptions::ForSpecies(species);
    auto a = GenerateWorld(options, 42);
    auto b = GenerateWorld(options, 42);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok());
    ASSERT_EQ(a->flowers.size(), b->flowers.size());
    ASSERT_EQ(a->leaves.size(), b->leaves.size());
    ASSERT_EQ(a->stems.size(), b->stems.size());
    for (size_t i = 0; i < a->flowers.size(); ++i) {
      EXPECT_EQ(a->flowers[i].pistil_in_world, b->flowers[i].pistil_in_world);
      EXPECT_EQ(a->flowers[i].axis_in_world, b->flowers[i].axis_in_world);
      EXPECT_EQ(a->flowers[i].texture_seed, b->flowers[i].texture_seed);
    }
    for (size_t i = 0; i < a->leaves.size(); ++i) {
      EXPECT_EQ(a->leaves[i].base_in_world, b->leaves[i].base_in_world);
    }
    EXPECT_EQ(a->lighting.direction_to_sun_in_world, b->lighting.direction_to_sun_in_world);
    EXPECT_EQ(a->imaging.exposure, b->imaging.exposure);
  }
}

TEST(SceneGenerator, DifferentSeedsGiveDifferentWorlds) {
  const SceneOptions options;
  auto a = GenerateWorld(options, 1);
  auto b = GenerateWorld(options, 2);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_FALSE(a->flowers.empty());
  ASSERT_FALSE(b->flowers.empty());
  EXPECT_NE(a->flowers[0].pistil_in_world, b->flowers[0].pistil_in_world);
}

// Every flower lies in the framing camera's view at the requested depth and tilt.
void ExpectFramed(const SceneOptions& options, const World& world) {
  const Rigid3& camera_from_world = world.framing_camera_from_world;
  const Eigen::Vector3d eye = camera_from_world.Inverse().translation;
  ASSERT_GE(static_cast<int>(world.flowers.size()), std::max(1, options.min_flowers / 2));
  for (const Flower& f : world.flowers) {
    const Eigen::Vector3d p = camera_from_world * f.pistil_in_world;
    EXPECT_GE(p.z(), options.depth_min_mm - 1e-6);
    EXPECT_LE(p.z(), options.depth_max_mm + 1e-6);
    const Eigen::Vector2d px = options.camera.Project(p);
    EXPECT_TRUE(options.camera.InImage(px, options.image_margin_px - 1e-6)) << px.transpose();
    const double tilt =
        std::acos(f.axis_in_world.dot((eye - f.pistil_in_world).normalized())) * 180.0 / M_PI;
    EXPECT_GE(tilt, options.tilt_min_deg - 1e-6);
    EXPECT_LE(tilt, options.tilt_max_deg + 1e-6);
    EXPECT_NEAR(f.axis_in_world.norm(), 1.0, 1e-12);
    EXPECT_GT(f.ring_offset_mm, 0.0);
  }
}

TEST(SceneGenerator, PlacesFlowersInViewAtTheSpeciesDepths) {
  for (Species species : {Species::kCantaloupe, Species::kChrysanthemum}) {
    const SceneOptions options = SceneOptions::ForSpecies(species);
    for (uint64_t seed = 1; seed <= 5; ++seed) {
      auto world = GenerateWorld(options, seed);
      ASSERT_TRUE(world.ok());
      ExpectFramed(options, *world);
    }
  }
  EXPECT_EQ(SceneOptions::ForSpecies(Species::kCantaloupe).depth_min_mm, 200.0);
  EXPECT_EQ(SceneOptions::ForSpecies(Species::kCantaloupe).depth_max_mm, 370.0);
  EXPECT_EQ(SceneOptions::ForSpecies(Species::kChrysanthemum).depth_min_mm, 150.0);
  EXPECT_EQ(SceneOptions::ForSpecies(Species::kChrysanthemum).depth_max_mm, 600.0);
}

TEST(SceneGenerator, HonoursADepthRangeInFrontOfAnyGivenCamera) {
  SceneOptions options = SceneOptions::ForSpecies(Species::kCantaloupe);
  options.framing_camera_from_world =
      LookAt(Eigen::Vector3d(400, -250, 700), Eigen::Vector3d(520, 300, 850),
             Eigen::Vector3d(0.2, 0, 1).normalized());
  options.depth_min_mm = 250;
  options.depth_max_mm = 300;
  options.min_flowers = options.max_flowers = 5;
  auto world = GenerateWorld(options, 7);
  ASSERT_TRUE(world.ok());
  EXPECT_EQ(world->flowers.size(), 5u);
  ExpectFramed(options, *world);
}

TEST(SceneGenerator, VariesTheLightAcrossSeeds) {
  std::set<LightPreset> presets;
  std::set<double> exposures;
  for (uint64_t seed = 0; seed < 24; ++seed) {
    auto world = GenerateWorld(SceneOptions{}, seed);
    ASSERT_TRUE(world.ok());
    presets.insert(world->lighting.preset);
    exposures.insert(world->imaging.exposure);
  }
  EXPECT_GE(presets.size(), 3u);
  EXPECT_EQ(exposures.size(), 24u);
}

TEST(SceneGenerator, FixedPresetAndNoEffectsAreHonoured) {
  SceneOptions options;
  options.light = LightPreset::kBacklight;
  options.sensor_noise = false;
  options.blur = false;
  auto world = GenerateWorld(options, 3);
  ASSERT_TRUE(world.ok());
  EXPECT_EQ(world->lighting.preset, LightPreset::kBacklight);
  EXPECT_EQ(world->imaging.read_noise_dn, 0.0);
  EXPECT_EQ(world->imaging.defocus_px, 0.0);
  EXPECT_EQ(world->imaging.motion_blur_px, 0.0);
  // Back light: the sun stands behind the plants, ahead of the camera's viewing direction.
  const Eigen::Vector3d view = world->framing_camera_from_world.Inverse().rotation *
                               Eigen::Vector3d::UnitZ();
  EXPECT_GT(world->lighting.direction_to_sun_in_world.dot(view), 0.0);
}

TEST(SceneGenerator, RejectsBadOptions) {
  SceneOptions options;
  options.min_flowers = 5;
  options.max_flowers = 2;
  EXPECT_FALSE(GenerateWorld(options, 1).ok());
  options = SceneOptions{};
  options.depth_min_mm = std::nan("");
  EXPECT_FALSE(GenerateWorld(options, 1).ok());
  options = SceneOptions{};
  options.depth_max_mm = 100;  // below the minimum
  EXPECT_FALSE(GenerateWorld(options, 1).ok());
  options = SceneOptions{};
  options.tilt_max_deg = 120;
  EXPECT_FALSE(GenerateWorld(options, 1).ok());
  options = SceneOptions{};
  options.camera.fx = -1;
  auto bad = GenerateWorld(options, 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace anthesis::robot::sim
