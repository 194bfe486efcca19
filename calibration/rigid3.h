// Rigid transforms named by their frames: `b_from_a * point_in_a = point_in_b`.
// Convention used everywhere: camera frame x right, y down, z forward; lengths in mm.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace anthesis {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3() = default;
  Rigid3(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r.normalized()), translation(t) {}
  Rigid3(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) : rotation(Eigen::Quaterniond(r).normalized()), translation(t) {}

  static Rigid3 Identity() { return Rigid3(); }

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = RotationMatrix();
    m.topRightCorner<3, 1>() = translation;
    return m;
  }

  Rigid3 Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return Rigid3(inv, -(inv * translation));
  }

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const { return rotation * point + translation; }
  Rigid3 operator*(const Rigid3& other) const {
    return Rigid3(rotation * other.rotation, rotation * other.translation + translation);
  }
};

// A pose looking from `eye` towards `target` with image-up roughly along `up` (world frame):
// returns camera_from_world for the camera convention above.
inline Rigid3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                     const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = (-up).cross(z);  // image y points down, so "down" = -up
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX().cross(z);
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_camera_rotation;
  world_from_camera_rotation << x, y, z;
  const Rigid3 world_from_camera(world_from_camera_rotation, eye);
  return world_from_camera.Inverse();
}

}  // namespace anthesis
