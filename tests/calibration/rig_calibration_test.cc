#include "calibration/rig_calibration.h"

#include <random>

#include <gtest/gtest.h>

namespace anthesis::calibration {
namespace {

const ChessboardSpec kBoard{9, 6, 20.0};

BoardObservation See(const CameraModel& camera, const Rigid3& camera_from_board, std::mt19937_64* rng, double noise) {
  std::normal_distribution<double> n(0.0, noise);
  BoardObservation v;
  v.image_size = cv::Size(camera.width, camera.height);
  v.board_points = kBoard.BoardPoints();
  for (const Eigen::Vector3d& p : v.board_points) v.corners_px.push_back(camera.Project(camera_from_board * p) + Eigen::Vector2d(n(*rng), n(*rng)));
  return v;
}

Eigen::Matrix3d Rotation(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz * M_PI / 180, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry * M_PI / 180, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx * M_PI / 180, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// A camera looking down from the carriage at a board on the bed: the carriage moves on a
// grid; the Y axis travels 1.5 % more than commanded (wrong steps/mm).
struct GantryScene {
  CameraModel camera = CameraModel::PaperC();
  Eigen::Matrix3d camera_from_gantry = Rotation(178.0, 1.5, 88.0);
  Eigen::Vector3d scale{1.0, 1.015, 1.0};
  Eigen::Vector3d camera_at_zero{120.0, 80.0, 400.0};   // camera centre in gantry coordinates
  Eigen::Vector3d board_origin{60.0, 40.0, 0.0};        // on the bed, gantry coordinates
  Eigen::Matrix3d gantry_from_board = Rotation(0, 0, 3.0);

  std::vector<GantryObservation> Views(bool move_z, double noise, uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::vector<GantryObservation> out;
    for (double x : {-40.0, 0.0, 40.0}) {
      for (double y : {-30.0, 0.0, 30.0}) {
        for (double z : move_z ? std::vector<double>{0.0, -60.0} : std::vector<double>{0.0}) {
          const Eigen::Vector3d p(x, y, z);
          const Eigen::Vector3d centre = camera_at_zero + scale.cwiseProduct(p);
          const Rigid3 camera_from_board(camera_from_gantry * gantry_from_board, camera_from_gantry * (board_origin - centre));
          out.push_back({p, See(camera, camera_from_board, &rng, noise)});
        }
      }
    }
    return out;
  }
};

TEST(CameraToGantry, RecoversRotationAndTheStepsPerMmError) {
  const GantryScene scene;
  auto result = CalibrateCameraToGantry(scene.camera, scene.Views(true, 0.15, 3));
  ASSERT_TRUE(result.ok()) << result.error().message;
  const double rotation_error = result->camera_from_gantry.angularDistance(Eigen::Quaterniond(scene.camera_from_gantry)) * 180 / M_PI;
  EXPECT_LT(rotation_error, 0.1);
  EXPECT_TRUE(result->rotation_std_deg.allFinite());
  for (int j = 0; j < 3; ++j) {
    EXPECT_TRUE(result->axis_moved[static_cast<size_t>(j)]);
    EXPECT_NEAR(result->axis_scale(j), scene.scale(j), std::max(4 * result->axis_scale_std(j), 1e-4)) << j;
    EXPECT_NEAR(result->axis_angles_deg(j), 90.0, 0.3);
  }
  EXPECT_NEAR(result->steps_per_mm_factor.y(), 1 / 1.015, 2e-3);
  EXPECT_LT(result->rms_px, 0.3);
  EXPECT_FALSE(result->translation_observable);
  EXPECT_NE(result->observability.find("board origin"), std::string::npos);
}

TEST(CameraToGantry, PlacesTheCameraWhenTheBoardOriginIsKnown) {
  const GantryScene scene;
  GantryCalibrationOptions options;
  options.board_origin_in_gantry_mm = scene.board_origin;
  auto result = CalibrateCameraToGantry(scene.camera, scene.Views(false, 0.1, 4), options);
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_TRUE(result->camera_in_gantry_at_zero_mm.has_value());
  EXPECT_LT((*result->camera_in_gantry_at_zero_mm - scene.camera_at_zero).norm(), 2.0);
  // Its uncertainty comes with it: the error is within a few std devs, and a touch-off's own
  // uncertainty adds to the solve's.
  ASSERT_TRUE(result->camera_in_gantry_std_mm.has_value());
  for (int j = 0; j < 3; ++j) {
    const double sd = (*result->camera_in_gantry_std_mm)(j);
    EXPECT_GT(sd, 0.0) << j;
    EXPECT_LT(std::abs((*result->camera_in_gantry_at_zero_mm)(j) - scene.camera_at_zero(j)), std::max(5.0 * sd, 0.05)) << j;
  }
  const CameraPlacement touched = PlaceCamera(*result, scene.board_origin, 0.5);
  EXPECT_LT((touched.camera_in_gantry_at_zero_mm - *result->camera_in_gantry_at_zero_mm).norm(), 1e-9);
  for (int j = 0; j < 3; ++j) EXPECT_GT(touched.std_mm(j), std::max(0.5, (*result->camera_in_gantry_std_mm)(j)) - 1e-9);
  EXPECT_FALSE(result->axis_moved[2]);
  EXPECT_TRUE(std::isnan(result->axis_scale.z()));  // Z never moved
  EXPECT_NE(result->observability.find("unmoved axis Z"), std::string::npos) << result->observability;
  EXPECT_NEAR(result->axis_scale.y(), 1.015, 3e-3);
}

TEST(CameraToGantry, RefusesMotionAlongOneLine) {
  const GantryScene scene;
  std::vector<GantryObservation> views = scene.Views(false, 0.1, 5);
  std::vector<GantryObservation> line;
  for (const GantryObservation& v : views) {
    if (v.gantry_position_mm.y() == 0.0) line.push_back(v);
  }
  auto result = CalibrateCameraToGantry(scene.camera, line);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().message.find("two axes"), std::string::npos) << result.error().message;
  EXPECT_FALSE(CalibrateCameraToGantry(scene.camera, {}).ok());
}

struct ArmScene {
  CameraModel camera = CameraModel::PaperC();
  Rigid3 gripper_from_camera{Rotation(-5, 3, 91), Eigen::Vector3d(30.0, -12.0, 55.0)};
  Rigid3 base_from_board{Rotation(180, 0, 10), Eigen::Vector3d(420.0, 30.0, 0.0)};

  // Gripper poses around a point above the board, rotated about several axes.
  std::vector<Rigid3> Poses(uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Rigid3> poses;
    for (int i = 0; i < 12; ++i) {
      const Eigen::Matrix3d r = Rotation(180 + 20 * u(rng), 20 * u(rng), 30 * u(rng));
      poses.emplace_back(r, Eigen::Vector3d(450 + 60 * u(rng), 60 + 60 * u(rng), 420 + 60 * u(rng)));
    }
    return poses;
  }
};

TEST(HandEye, EyeInHandRefinesOpenCvsEstimate) {
  const ArmScene scene;
  std::mt19937_64 rng(9);
  std::vector<HandEyeObservation> views;
  for (const Rigid3& base_from_gripper : scene.Poses(1)) {
    // camera_from_board = camera_from_gripper * gripper_from_base * base_from_board
    const Rigid3 camera_from_board = scene.gripper_from_camera.Inverse() * base_from_gripper.Inverse() * scene.base_from_board;
    views.push_back({base_from_gripper, See(scene.camera, camera_from_board, &rng, 0.2)});
  }
  auto result = CalibrateHandEye(scene.camera, views);
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_LT((result->camera_mount.translation - scene.gripper_from_camera.translation).norm(), 1.0);
  EXPECT_LT(result->camera_mount.rotation.angularDistance(scene.gripper_from_camera.rotation) * 180 / M_PI, 0.1);
  EXPECT_LT((result->board_mount.translation - scene.base_from_board.translation).norm(), 1.5);
  EXPECT_LE(result->rms_px, result->opencv_rms_px + 1e-9);
  EXPECT_LT(result->rms_px, 0.35);
  EXPECT_FALSE(result->opencv_method.empty());
  ASSERT_EQ(result->camera_mount_parameters.size(), 6u);
  for (const ParameterEstimate& p : result->camera_mount_parameters) EXPECT_TRUE(std::isfinite(p.std_dev)) << p.name;
}

TEST(HandEye, EyeToHandToo) {
  const ArmScene scene;
  const Rigid3 base_from_camera(Rotation(180, 0, 0), Eigen::Vector3d(450.0, 60.0, 900.0));
  const Rigid3 gripper_from_board(Rotation(0, 0, 15), Eigen::Vector3d(-90.0, -50.0, 20.0));
  std::mt19937_64 rng(10);
  std::vector<HandEyeObservation> views;
  for (const Rigid3& base_from_gripper : scene.Poses(2)) {
    const Rigid3 pose(Rotation(20 * std::sin(views.size()), 15 * std::cos(views.size()), 10.0 * views.size()),
                      base_from_gripper.translation - Eigen::Vector3d(0, 0, 100));
    const Rigid3 camera_from_board = base_from_camera.Inverse() * pose * gripper_from_board;
    views.push_back({pose, See(scene.camera, camera_from_board, &rng, 0.2)});
  }
  HandEyeOptions options;
  options.setup = HandEyeSetup::kEyeToHand;
  auto result = CalibrateHandEye(scene.camera, views, options);
  ASSERT_TRUE(result.ok()) << result.error().message;
  EXPECT_LT((result->camera_mount.translation - base_from_camera.translation).norm(), 3.0);
  EXPECT_LT((result->board_mount.translation - gripper_from_board.translation).norm(), 3.0);
}

TEST(HandEye, RefusesPosesThatOnlyTranslate) {
  const ArmScene scene;
  std::mt19937_64 rng(11);
  std::vector<HandEyeObservation> views;
  for (double x : {0.0, 30.0, 60.0, 90.0}) {
    const Rigid3 base_from_gripper(Rotation(180, 0, 0), Eigen::Vector3d(450 + x, 60, 420));
    const Rigid3 camera_from_board = scene.gripper_from_camera.Inverse() * base_from_gripper.Inverse() * scene.base_from_board;
    views.push_back({base_from_gripper, See(scene.camera, camera_from_board, &rng, 0.2)});
  }
  auto result = CalibrateHandEye(scene.camera, views);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().message.find("two axes"), std::string::npos);
}

}  // namespace
}  // namespace anthesis::calibration
