#include "calibration/camera_model.h"

#include <gtest/gtest.h>

#include "calibration/rigid3.h"

namespace anthesis::calibration {
namespace {

class CameraModelLensTest : public ::testing::TestWithParam<LensModel> {};

CameraModel CameraFor(LensModel lens) {
  CameraModel camera = CameraModel::PaperC();
  camera.lens = lens;
  if (lens == LensModel::kPinhole8) {
    camera.distortion = {0.1, -0.2, 0.001, -0.002, 0.05, 0.02, -0.01, 0.005};
  } else if (lens == LensModel::kFisheye) {
    camera.distortion = {-0.02, 0.01, -0.003, 0.001};
  }
  return camera;
}

TEST_P(CameraModelLensTest, ProjectThenBackProjectRoundTrips) {
  const CameraModel camera = CameraFor(GetParam());
  ASSERT_TRUE(camera.Validate().ok());
  for (double u = 10; u < camera.width; u += 57) {
    for (double v = 10; v < camera.height; v += 41) {
      const Eigen::Vector2d pixel(u, v);
      const Eigen::Vector3d point = camera.BackProject(pixel, 300.0);
      EXPECT_NEAR(point.z(), 300.0, 1e-12);
      const Eigen::Vector2d again = camera.Project(point);
      EXPECT_NEAR(again.x(), u, 1e-6) << "at " << u << "," << v;
      EXPECT_NEAR(again.y(), v, 1e-6) << "at " << u << "," << v;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllLenses, CameraModelLensTest,
                         ::testing::Values(LensModel::kPinhole5, LensModel::kPinhole8,
                                           LensModel::kFisheye),
                         [](const auto& info) { return std::string(LensModelName(info.param)); });

TEST(CameraModel, IdealPinholeProjectsByHand) {
  const CameraModel camera = CameraModel::Ideal(640, 480, 800.0, 320.0, 240.0);
  const Eigen::Vector2d p = camera.Project({10.0, -20.0, 400.0});
  EXPECT_DOUBLE_EQ(p.x(), 320.0 + 800.0 * 10.0 / 400.0);
  EXPECT_DOUBLE_EQ(p.y(), 240.0 - 800.0 * 20.0 / 400.0);
  EXPECT_TRUE(std::isnan(camera.Project({0, 0, -1}).x()));
}

TEST(CameraModel, ValidateRejectsBadValues) {
  CameraModel camera;
  camera.fx = std::nan("");
  EXPECT_FALSE(camera.Validate().ok());
  camera = CameraModel();
  camera.distortion = {0.1, 0.2};
  EXPECT_FALSE(camera.Validate().ok());
  camera = CameraModel();
  camera.width = 0;
  EXPECT_FALSE(camera.Validate().ok());
}

TEST(Rigid3, LookAtPutsTargetOnOpticalAxis) {
  const Eigen::Vector3d eye(100, 50, -300), target(0, 0, 0);
  const Rigid3 camera_from_world = LookAt(eye, target, Eigen::Vector3d(0, -1, 0));
  const Eigen::Vector3d t = camera_from_world * target;
  EXPECT_NEAR(t.x(), 0, 1e-9);
  EXPECT_NEAR(t.y(), 0, 1e-9);
  EXPECT_NEAR(t.z(), (target - eye).norm(), 1e-9);
  const Rigid3 round = camera_from_world.Inverse() * camera_from_world;
  EXPECT_NEAR(round.translation.norm(), 0, 1e-9);
}

}  // namespace
}  // namespace anthesis::calibration
