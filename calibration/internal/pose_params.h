// Conversions between Rigid3 and the 6-double pose blocks the solvers optimise
// ([angle-axis (3), translation (3)]), and between the camera model and its intrinsics block.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Geometry>
#include <ceres/rotation.h>

#include "calibration/camera_model.h"
#include "calibration/rigid3.h"

namespace anthesis::calibration::internal {

using PoseBlock = std::array<double, 6>;

inline PoseBlock ToPoseBlock(const Rigid3& pose) {
  PoseBlock block{};
  const Eigen::Matrix3d r = pose.RotationMatrix();
  // ceres expects column-major rotation matrices.
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(r.data()), block.data());
  block[3] = pose.translation.x();
  block[4] = pose.translation.y();
  block[5] = pose.translation.z();
  return block;
}

inline Rigid3 FromPoseBlock(const double* block) {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(block, ceres::ColumnMajorAdapter3x3(r.data()));
  return Rigid3(r, Eigen::Vector3d(block[3], block[4], block[5]));
}

inline std::vector<double> ToIntrinsicsBlock(const CameraModel& camera) {
  std::vector<double> block = {camera.fx, camera.fy, camera.cx, camera.cy};
  block.insert(block.end(), camera.distortion.begin(), camera.distortion.end());
  return block;
}

inline void FromIntrinsicsBlock(const double* block, CameraModel* camera) {
  camera->fx = block[0];
  camera->fy = block[1];
  camera->cx = block[2];
  camera->cy = block[3];
  camera->distortion.assign(block + 4, block + 4 + DistortionCount(camera->lens));
}

}  // namespace anthesis::calibration::internal
