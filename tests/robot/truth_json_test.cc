#include "robot/sim/truth_json.h"

#include <gtest/gtest.h>

#include "robot/sim/scene_generator.h"

namespace anthesis::robot::sim {
namespace {

TEST(TruthJson, ViewTruthRoundTrips) {
  auto world = GenerateWorld(SceneOptions::ForSpecies(vision::Species::kChrysanthemum), 2);
  ASSERT_TRUE(world.ok());
  auto renderer = SceneRenderer::Create(calibration::CameraModel::PaperC());
  ASSERT_TRUE(renderer.ok());
  auto view = renderer->Render(*world, world->framing_camera_from_world);
  ASSERT_TRUE(view.ok());
  const ViewTruth& truth = view->truth;
  const nlohmann::json j = ViewTruthToJson(truth);
  auto back = ViewTruthFromJson(nlohmann::json::parse(j.dump()));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->camera.fx, truth.camera.fx);
  EXPECT_EQ(back->camera.distortion, truth.camera.distortion);
  EXPECT_LT((back->camera_from_world.translation - truth.camera_from_world.translation).norm(), 1e-9);
  ASSERT_EQ(back->flowers.size(), truth.flowers.size());
  for (size_t i = 0; i < truth.flowers.size(); ++i) {
    const FlowerViewTruth& a = truth.flowers[i];
    const FlowerViewTruth& b = back->flowers[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.pistil_px, b.pistil_px);
    EXPECT_EQ(a.centre_px, b.centre_px);
    EXPECT_EQ(a.orientation_deg, b.orientation_deg);
    EXPECT_EQ(a.visible_pixels, b.visible_pixels);
    EXPECT_EQ(a.bbox, b.bbox);
    EXPECT_EQ(a.stamen_visible_pixels, b.stamen_visible_pixels);
    EXPECT_EQ(a.axis_in_camera, b.axis_in_camera);
  }
}

TEST(TruthJson, MalformedInputIsAnErrorNotAnException) {
  auto r = ViewTruthFromJson(nlohmann::json::parse(R"({"camera": {"width": "wide"}})"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kParseError);
  EXPECT_FALSE(PoseFromJson(nlohmann::json::parse(R"({"rotation_wxyz": [0, 0, 0, 0], "translation_mm": [0, 0, 0]})")).ok());
}

}  // namespace
}  // namespace anthesis::robot::sim
