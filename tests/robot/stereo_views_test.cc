#include "robot/sim/stereo_views.h"

#include <gtest/gtest.h>

#include "robot/sim/scene_generator.h"
#include "tests/robot/sim_test_support.h"

namespace anthesis::robot::sim {
namespace {

TEST(StereoViews, GantryMoveTranslatesTheCameraCentreOnly) {
  const Rigid3 first = testing::TestCameraPose();
  const Eigen::Vector3d offset(30, -5, 12);
  const Rigid3 second = GantryMovedCamera(first, offset);
  EXPECT_LT((second.Inverse().translation - (first.Inverse().translation + offset)).norm(), 1e-9);
  EXPECT_LT(second.rotation.angularDistance(first.rotation), 1e-12);
}

TEST(StereoViews, BinocularRightCameraSitsBaselineAlongTheLeftXAxis) {
  const Rigid3 left = LookAt(Eigen::Vector3d(10, 20, 700), Eigen::Vector3d(50, 40, 0),
                             Eigen::Vector3d::UnitY());
  const Rigid3 right = BinocularRightCamera(left);
  const Eigen::Vector3d x_axis = left.Inverse().rotation * Eigen::Vector3d::UnitX();
  EXPECT_LT((right.Inverse().translation - left.Inverse().translation - kPaperHBaselineMm * x_axis).norm(),
            1e-9);
  EXPECT_DOUBLE_EQ(kPaperHBaselineMm, 48.49);
}

TEST(StereoViews, BinocularPairDisparityMatchesTheDepth) {
  const World world = testing::OneFlowerWorld(vision::Species::kChrysanthemum, 5.0);
  auto renderer = SceneRenderer::Create(calibration::CameraModel::PaperC());
  ASSERT_TRUE(renderer.ok());
  auto pair = RenderBinocularPair(*renderer, world, testing::TestCameraPose());
  ASSERT_TRUE(pair.ok()) << pair.error().message;
  const calibration::CameraModel& cam = renderer->camera();
  const FlowerViewTruth& l = pair->first.truth.flowers[0];
  const FlowerViewTruth& r = pair->second.truth.flowers[0];
  // On undistorted coordinates of a rectified pair: x_l - x_r = f * b / z, same row.
  const Eigen::Vector2d ul = cam.UndistortPixel(l.pistil_px), ur = cam.UndistortPixel(r.pistil_px);
  EXPECT_NEAR(ul.x() - ur.x(), cam.fx * kPaperHBaselineMm / l.pistil_in_camera.z(), 1e-6);
  EXPECT_NEAR(ul.y(), ur.y(), 1e-6);
  EXPECT_GT(r.visible_pixels, 1000);
  EXPECT_LT((pair->second_from_first.translation - Eigen::Vector3d(-kPaperHBaselineMm, 0, 0)).norm(), 1e-9);
  EXPECT_FALSE(RenderBinocularPair(*renderer, world, testing::TestCameraPose(), 0.0).ok());
}

TEST(StereoViews, GantryPairSeesTheFlowerShifted) {
  const World world = testing::OneFlowerWorld(vision::Species::kCantaloupe, 20.0);
  auto renderer = SceneRenderer::Create(calibration::CameraModel::PaperC());
  ASSERT_TRUE(renderer.ok());
  auto pair = RenderGantryPair(*renderer, world, testing::TestCameraPose(), Eigen::Vector3d(20, 0, 0));
  ASSERT_TRUE(pair.ok());
  // The camera moved +X (image right): the flower moves left in the image.
  EXPECT_LT(pair->second.truth.flowers[0].pistil_px.x(), pair->first.truth.flowers[0].pistil_px.x() - 30);
  EXPECT_FALSE(RenderGantryPair(*renderer, world, testing::TestCameraPose(),
                                Eigen::Vector3d(std::nan(""), 0, 0)).ok());
}

}  // namespace
}  // namespace anthesis::robot::sim
