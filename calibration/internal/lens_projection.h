// Templated projection through the three lens models, for Ceres automatic differentiation.
// It mirrors CameraModel::Distort/Project exactly (tests compare the two). The intrinsics
// block of every solver is [fx, fy, cx, cy, distortion...] in OpenCV's coefficient order.
#pragma once

#include <cmath>
#include <type_traits>
#include <utility>

#include <ceres/jet.h>
#include <ceres/rotation.h>

#include "calibration/camera_model.h"

namespace anthesis::calibration::internal {

template <LensModel kLens>
constexpr int kDistortionCount = kLens == LensModel::kPinhole5 ? 5 : kLens == LensModel::kPinhole8 ? 8 : 4;
template <LensModel kLens>
constexpr int kIntrinsicCount = 4 + kDistortionCount<kLens>;

// Calls f(std::integral_constant<LensModel, kLens>{}) for the runtime lens, so solvers are
// written once and instantiated per model.
template <typename F>
decltype(auto) DispatchLens(LensModel lens, F&& f) {
  switch (lens) {
    case LensModel::kPinhole8:
      return f(std::integral_constant<LensModel, LensModel::kPinhole8>{});
    case LensModel::kFisheye:
      return f(std::integral_constant<LensModel, LensModel::kFisheye>{});
    case LensModel::kPinhole5:
    default:
      return f(std::integral_constant<LensModel, LensModel::kPinhole5>{});
  }
}

// Normalised undistorted (x, y) -> distorted, as CameraModel::Distort.
template <LensModel kLens, typename T>
void DistortNormalized(const T* d, const T& x, const T& y, T* xd, T* yd) {
  using std::atan;
  using std::sqrt;
  const T r2 = x * x + y * y;
  if constexpr (kLens == LensModel::kFisheye) {
    if (r2 < T(1e-24)) {
      *xd = x;
      *yd = y;
      return;
    }
    const T r = sqrt(r2);
    const T theta = atan(r);
    const T t2 = theta * theta;
    const T theta_d = theta * (T(1) + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))));
    const T scale = theta_d / r;
    *xd = x * scale;
    *yd = y * scale;
  } else {
    T radial = T(1) + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    if constexpr (kLens == LensModel::kPinhole8) {
      radial /= T(1) + r2 * (d[5] + r2 * (d[6] + r2 * d[7]));
    }
    *xd = x * radial + T(2) * d[2] * x * y + d[3] * (r2 + T(2) * x * x);
    *yd = y * radial + d[2] * (r2 + T(2) * y * y) + T(2) * d[3] * x * y;
  }
}

// Point in the camera frame -> distorted pixel. False for points at or behind the camera.
template <LensModel kLens, typename T>
bool ProjectPoint(const T* intrinsics, const T* point_in_camera, T* pixel) {
  if (!(point_in_camera[2] > T(1e-12))) return false;
  const T x = point_in_camera[0] / point_in_camera[2];
  const T y = point_in_camera[1] / point_in_camera[2];
  T xd;
  T yd;
  DistortNormalized<kLens>(intrinsics + 4, x, y, &xd, &yd);
  pixel[0] = intrinsics[0] * xd + intrinsics[2];
  pixel[1] = intrinsics[1] * yd + intrinsics[3];
  return true;
}

// A pose block [angle-axis (3), translation (3)]: b_from_a * point_in_a.
template <typename T>
void TransformPoint(const T* b_from_a, const T* point_in_a, T* point_in_b) {
  ceres::AngleAxisRotatePoint(b_from_a, point_in_a, point_in_b);
  point_in_b[0] += b_from_a[3];
  point_in_b[1] += b_from_a[4];
  point_in_b[2] += b_from_a[5];
}

}  // namespace anthesis::calibration::internal
