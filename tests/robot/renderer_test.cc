#include "robot/sim/renderer.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "robot/sim/chessboard_scene.h"
#include "robot/sim/scene_generator.h"
#include "tests/robot/sim_test_support.h"

namespace anthesis::robot::sim {
namespace {

using testing::OneFlowerWorld;
using testing::TestCameraPose;
using vision::Species;

class Renderer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto r = SceneRenderer::Create(calibration::CameraModel::PaperC());
    ASSERT_TRUE(r.ok()) << r.error().message;
    renderer_ = new SceneRenderer(std::move(r).value());
  }
  static void TearDownTestSuite() {
    delete renderer_;
    renderer_ = nullptr;
  }
  static RenderedView Render(const World& world, const Rigid3& pose) {
    auto view = renderer_->Render(world, pose);
    EXPECT_TRUE(view.ok()) << view.error().message;
    return view.ok() ? std::move(view).value() : RenderedView{};
  }
  static SceneRenderer* renderer_;
};
SceneRenderer* Renderer::renderer_ = nullptr;

double MaxAbsDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

TEST_F(Renderer, OutputsHaveTheDocumentedTypesAndSize) {
  const RenderedView v = Render(OneFlowerWorld(Species::kCantaloupe), TestCameraPose());
  EXPECT_EQ(v.image.type(), CV_8UC3);
  EXPECT_EQ(v.instance_mask.type(), CV_16UC1);
  EXPECT_EQ(v.part_mask.type(), CV_8UC1);
  EXPECT_EQ(v.depth_mm.type(), CV_32FC1);
  for (const cv::Mat* m : {&v.image, &v.instance_mask, &v.part_mask, &v.depth_mm}) {
    EXPECT_EQ(m->cols, 640);
    EXPECT_EQ(m->rows, 480);
  }
}

TEST_F(Renderer, SameSeedGivesTheSameBytesForAnyThreadCount) {
  auto world = GenerateWorld(SceneOptions::ForSpecies(Species::kChrysanthemum), 11);
  ASSERT_TRUE(world.ok());
  std::vector<RenderedView> views;
  for (int threads : {1, 2, 3}) {
    RenderOptions options;
    options.threads = threads;
    auto r = SceneRenderer::Create(calibration::CameraModel::PaperC(), options);
    ASSERT_TRUE(r.ok());
    auto v = r->Render(*world, world->framing_camera_from_world);
    ASSERT_TRUE(v.ok());
    views.push_back(std::move(v).value());
  }
  auto again = GenerateWorld(SceneOptions::ForSpecies(Species::kChrysanthemum), 11);
  views.push_back(Render(*again, again->framing_camera_from_world));
  for (size_t i = 1; i < views.size(); ++i) {
    EXPECT_EQ(MaxAbsDiff(views[0].image, views[i].image), 0.0) << "run " << i;
    EXPECT_EQ(MaxAbsDiff(views[0].instance_mask, views[i].instance_mask), 0.0);
    EXPECT_EQ(MaxAbsDiff(views[0].part_mask, views[i].part_mask), 0.0);
    EXPECT_EQ(MaxAbsDiff(views[0].depth_mm, views[i].depth_mm), 0.0);
    for (size_t f = 0; f < views[0].truth.flowers.size(); ++f) {
      EXPECT_EQ(views[0].truth.flowers[f].visible_pixels, views[i].truth.flowers[f].visible_pixels);
      EXPECT_EQ(views[0].truth.flowers[f].unoccluded_pixels,
                views[i].truth.flowers[f].unoccluded_pixels);
    }
  }
  // And a different seed renders differently.
  auto other = GenerateWorld(SceneOptions::ForSpecies(Species::kChrysanthemum), 12);
  EXPECT_GT(MaxAbsDiff(views[0].image, Render(*other, other->framing_camera_from_world).image), 0.0);
}

TEST_F(Renderer, APreparedSceneRendersTheSameBytes) {
  auto world = GenerateWorld(SceneOptions{}, 21);
  ASSERT_TRUE(world.ok());
  auto prepared = renderer_->Prepare(*world);
  ASSERT_TRUE(prepared.ok());
  const Rigid3 pose = world->framing_camera_from_world;
  const RenderedView direct = Render(*world, pose);
  for (int i = 0; i < 2; ++i) {
    auto again = renderer_->Render(*prepared, pose);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(MaxAbsDiff(direct.image, again->image), 0.0);
    EXPECT_EQ(MaxAbsDiff(direct.depth_mm, again->depth_mm), 0.0);
  }
  EXPECT_EQ(prepared->world().flowers.size(), world->flowers.size());
  EXPECT_FALSE(renderer_->Render(PreparedScene{}, pose).ok());
}

TEST_F(Renderer, TruthPixelsAreTheProjectionsOfThe3DTruth) {
  for (Species species : {Species::kCantaloupe, Species::kChrysanthemum}) {
    auto world = GenerateWorld(SceneOptions::ForSpecies(species), 3);
    ASSERT_TRUE(world.ok());
    const Rigid3 pose = world->framing_camera_from_world;
    const RenderedView v = Render(*world, pose);
    const calibration::CameraModel& camera = renderer_->camera();
    ASSERT_EQ(v.truth.flowers.size(), world->flowers.size());
    for (size_t i = 0; i < world->flowers.size(); ++i) {
      const Flower& f = world->flowers[i];
      const FlowerViewTruth& t = v.truth.flowers[i];
      EXPECT_EQ(t.id, f.id);
      const Eigen::Vector3d ring = f.pistil_in_world + f.ring_offset_mm * f.axis_in_world;
      EXPECT_LT((t.ring_centre_in_world - ring).norm(), 1e-9);
      EXPECT_LT((t.pistil_px - camera.Project(pose * f.pistil_in_world)).norm(), 1e-9);
      EXPECT_LT((t.centre_px - camera.Project(pose * ring)).norm(), 1e-9);
      EXPECT_LT((t.pistil_in_camera - pose * f.pistil_in_world).norm(), 1e-9);
      EXPECT_LT((t.axis_in_camera - pose.rotation * f.axis_in_world).norm(), 1e-9);
      const double expected_deg = std::atan2(t.centre_px.y() - t.pistil_px.y(),
                                             t.centre_px.x() - t.pistil_px.x()) * 180.0 / M_PI;
      EXPECT_NEAR(t.orientation_deg, expected_deg, 1e-9);
      EXPECT_GT(t.orientation_deg, -180.0);
      EXPECT_LE(t.orientation_deg, 180.0);
      const Eigen::Vector3d to_camera = (pose.Inverse().translation - f.pistil_in_world).normalized();
      EXPECT_NEAR(std::cos(t.tilt_deg * M_PI / 180.0), f.axis_in_world.dot(to_camera), 1e-9);
    }
  }
}

TEST_F(Renderer, MaskHoldsThePistilOfEveryVisibleFlowerAndCountsMatch) {
  for (Species species : {Species::kCantaloupe, Species::kChrysanthemum}) {
    for (uint64_t seed : {1u, 2u}) {
      auto world = GenerateWorld(SceneOptions::ForSpecies(species), seed);
      ASSERT_TRUE(world.ok());
      const RenderedView v = Render(*world, world->framing_camera_from_world);
      int checked = 0;
      for (const FlowerViewTruth& t : v.truth.flowers) {
        const int visible = cv::countNonZero(v.instance_mask == t.id);
        EXPECT_EQ(visible, t.visible_pixels);
        EXPECT_LE(t.visible_pixels, t.unoccluded_pixels);
        if (!t.pistil_visible) continue;
        ++checked;
        const cv::Point a(static_cast<int>(std::lround(t.pistil_px.x())),
                          static_cast<int>(std::lround(t.pistil_px.y())));
        EXPECT_EQ(v.instance_mask.at<uint16_t>(a), t.id) << "flower " << t.id;
        const auto part = static_cast<Part>(v.part_mask.at<uint8_t>(a));
        EXPECT_EQ(part, species == Species::kCantaloupe ? Part::kPistil : Part::kStamen);
        EXPECT_TRUE(t.bbox.contains(a));
        if (species == Species::kChrysanthemum) {
          // The stamen centroid is the mean of this flower's visible stamen pixels.
          cv::Mat stamen = (v.instance_mask == t.id) & (v.part_mask == static_cast<int>(Part::kStamen));
          const cv::Moments m = cv::moments(stamen, true);
          ASSERT_GT(m.m00, 0);
          EXPECT_NEAR(t.stamen_centroid_px.x(), m.m10 / m.m00, 1e-6);
          EXPECT_NEAR(t.stamen_centroid_px.y(), m.m01 / m.m00, 1e-6);
        }
      }
      EXPECT_GT(checked, 0);
    }
  }
}

TEST_F(Renderer, ALeafInFrontReducesTheVisibleFraction) {
  World world = OneFlowerWorld(Species::kCantaloupe);
  const RenderedView clear = Render(world, TestCameraPose());
  const FlowerViewTruth& before = clear.truth.flowers[0];
  EXPECT_GT(before.unoccluded_pixels, 2000);
  EXPECT_EQ(before.visible_pixels, before.unoccluded_pixels);
  EXPECT_DOUBLE_EQ(before.visible_fraction, 1.0);
  EXPECT_TRUE(before.pistil_visible);

  // A leaf 40 mm in front of the flower whose blade covers its right half.
  Leaf leaf;
  leaf.normal_in_world = -Eigen::Vector3d::UnitY();
  leaf.tip_direction_in_world = Eigen::Vector3d::UnitX();
  leaf.base_in_world = Eigen::Vector3d(3, -40, 500);
  leaf.length_mm = 90;
  leaf.width_mm = 80;
  leaf.lobe_depth = 0.1;
  leaf.color = {0.05f, 0.2f, 0.04f};
  world.leaves.push_back(leaf);
  const RenderedView hidden = Render(world, TestCameraPose());
  const FlowerViewTruth& after = hidden.truth.flowers[0];
  EXPECT_EQ(after.unoccluded_pixels, before.unoccluded_pixels);
  EXPECT_LT(after.visible_fraction, 0.75);
  EXPECT_GT(after.visible_fraction, 0.25);
  EXPECT_LT(after.visible_pixels, before.visible_pixels);
  EXPECT_EQ(cv::countNonZero(hidden.part_mask == static_cast<int>(Part::kLeaf)) > 0, true);
}

TEST_F(Renderer, FlowersStandOutFromLeavesInColour) {
  for (Species species : {Species::kCantaloupe, Species::kChrysanthemum}) {
    auto world = GenerateWorld(SceneOptions::ForSpecies(species), 4);
    ASSERT_TRUE(world.ok());
    const RenderedView v = Render(*world, world->framing_camera_from_world);
    const cv::Mat flower = v.instance_mask > 0;
    const cv::Mat leaf = v.part_mask == static_cast<int>(Part::kLeaf);
    ASSERT_GT(cv::countNonZero(flower), 500);
    ASSERT_GT(cv::countNonZero(leaf), 5000);
    const cv::Scalar f = cv::mean(v.image, flower), l = cv::mean(v.image, leaf);
    // Yellow or white petals: much more red than leaves, and brighter.
    EXPECT_GT(f[2] - l[2], 40.0) << "flower BGR " << f << " leaf BGR " << l;
    EXPECT_GT(f[0] + f[1] + f[2], l[0] + l[1] + l[2] + 100.0);
  }
}

TEST_F(Renderer, AnyCameraPoseWorks) {
  const World world = OneFlowerWorld(Species::kChrysanthemum, 10.0);
  const Eigen::Vector3d pistil = world.flowers[0].pistil_in_world;
  const Eigen::Vector3d facing = world.flowers[0].axis_in_world;
  // Obliquely from the flower's front, from below, with the camera rolled.
  const Eigen::Vector3d eye = pistil + 220.0 * (facing + Eigen::Vector3d(0.5, 0, -0.6)).normalized();
  const Rigid3 oblique = LookAt(eye, pistil, Eigen::Vector3d(0.4, 0.3, 1).normalized());
  const RenderedView v = Render(world, oblique);
  const FlowerViewTruth& t = v.truth.flowers[0];
  EXPECT_TRUE(t.pistil_in_image);
  EXPECT_LT((t.pistil_px - Eigen::Vector2d(316, 242)).norm(), 60.0);  // aimed at it
  EXPECT_GT(t.visible_pixels, 1000);
  EXPECT_GT(t.tilt_deg, 30.0);
  if (t.pistil_visible) {
    EXPECT_EQ(v.instance_mask.at<uint16_t>(static_cast<int>(std::lround(t.pistil_px.y())),
                                           static_cast<int>(std::lround(t.pistil_px.x()))),
              1);
  }
  // From behind: the petals' backs are seen, the stamen disc is not.
  const Rigid3 behind = LookAt(pistil - 250.0 * facing, pistil, Eigen::Vector3d::UnitZ());
  const RenderedView back = Render(world, behind);
  EXPECT_GT(back.truth.flowers[0].visible_pixels, 1000);
  EXPECT_FALSE(back.truth.flowers[0].pistil_visible);
  EXPECT_GT(back.truth.flowers[0].tilt_deg, 150.0);
  // Looking at the sky: no flower, but a sensible (not black) image.
  const Eigen::Vector3d below = pistil + Eigen::Vector3d(0, -200, 0);
  const Rigid3 up = LookAt(below, below + Eigen::Vector3d(0, -0.3, 1), Eigen::Vector3d::UnitY());
  const RenderedView sky = Render(world, up);
  EXPECT_EQ(cv::countNonZero(sky.instance_mask), 0);
  EXPECT_GT(cv::mean(sky.image)[0], 60.0);
}

TEST_F(Renderer, DepthMapAgreesWithTheGeometry) {
  // On a chessboard the depth of every pixel is the plane's depth along that pixel's ray.
  auto world = MakeChessboardWorld(ChessboardSceneOptions{}, 1);
  ASSERT_TRUE(world.ok());
  const calibration::CameraModel& camera = renderer_->camera();
  auto pose = SampleChessboardCameraPose(camera, *world->chessboard, ChessboardPoseOptions{}, 5);
  ASSERT_TRUE(pose.ok());
  const RenderedView v = Render(*world, *pose);
  const Rigid3 camera_from_board = *pose * world->chessboard->world_from_board;
  const Eigen::Vector3d n = camera_from_board.rotation * Eigen::Vector3d::UnitZ();
  const double d = n.dot(camera_from_board.translation);
  int checked = 0;
  for (int y = 5; y < camera.height; y += 23) {
    for (int x = 5; x < camera.width; x += 23) {
      if (v.part_mask.at<uint8_t>(y, x) != static_cast<int>(Part::kChessboard)) continue;
      const Eigen::Vector3d ray = camera.PixelRay(Eigen::Vector2d(x, y));
      const double z = ray.z() * d / n.dot(ray);
      EXPECT_NEAR(v.depth_mm.at<float>(y, x), z, 0.05) << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
  // At a flower's pistil pixel the depth is the stigma's front surface.
  const World flower = OneFlowerWorld(Species::kCantaloupe, 0.0);
  const RenderedView fv = Render(flower, TestCameraPose());
  const FlowerViewTruth& t = fv.truth.flowers[0];
  const float z = fv.depth_mm.at<float>(static_cast<int>(std::lround(t.pistil_px.y())),
                                        static_cast<int>(std::lround(t.pistil_px.x())));
  EXPECT_NEAR(z, t.pistil_in_camera.z() - flower.flowers[0].centre_radius_mm, 0.1);
  // Where nothing is hit the depth is 0.
  const Rigid3 up = LookAt(Eigen::Vector3d(0, -200, 500), Eigen::Vector3d(0, -230, 600), Eigen::Vector3d::UnitY());
  EXPECT_EQ(cv::countNonZero(Render(flower, up).depth_mm), 0);
}

TEST_F(Renderer, RejectsInvalidInput) {
  World world = OneFlowerWorld(Species::kCantaloupe);
  world.flowers[0].pistil_in_world.x() = std::nan("");
  auto bad_world = renderer_->Render(world, TestCameraPose());
  ASSERT_FALSE(bad_world.ok());
  EXPECT_EQ(bad_world.error().code, ErrorCode::kInvalidArgument);
  Rigid3 bad_pose = TestCameraPose();
  bad_pose.translation.y() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(renderer_->Render(OneFlowerWorld(Species::kCantaloupe), bad_pose).ok());
  RenderOptions options;
  options.edge_samples = 0;
  EXPECT_FALSE(SceneRenderer::Create(calibration::CameraModel::PaperC(), options).ok());
  calibration::CameraModel camera;
  camera.distortion = {0.1};
  EXPECT_FALSE(SceneRenderer::Create(camera).ok());
}

}  // namespace
}  // namespace anthesis::robot::sim
