// The lens rays of one camera model: normalised undistorted coordinates (x/z, y/z) at every
// pixel corner, from CameraModel::Undistort; rays inside a pixel are bilinear between its
// corners (the map is smooth: the error is far below 1e-3 px). Also the bounds of each tile's
// rays, for culling objects per tile.
#pragma once

#include <vector>

#include "calibration/camera_model.h"

namespace anthesis::robot::sim::internal {

struct TileBounds {
  float x_lo, x_hi, y_lo, y_hi;  // normalised coordinates
  bool valid;                    // false when no ray of the tile is valid
};

struct RayTable {
  static constexpr int kTile = 16;
  int width = 0, height = 0;
  int tiles_x = 0, tiles_y = 0;
  std::vector<float> corner_x;  // (width + 1) * (height + 1), NaN where the lens model fails
  std::vector<float> corner_y;
  std::vector<TileBounds> tiles;

  static RayTable Build(const calibration::CameraModel& camera, int threads);

  // Normalised ray at pixel coordinates (px, py), OpenCV convention; false if invalid.
  bool At(float px, float py, float* nx, float* ny) const {
    float gx = px + 0.5f, gy = py + 0.5f;
    int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
    if (gx < 0.f || gy < 0.f) return false;
    if (ix >= width) ix = width - 1;
    if (iy >= height) iy = height - 1;
    const float fx = gx - static_cast<float>(ix), fy = gy - static_cast<float>(iy);
    const size_t stride = static_cast<size_t>(width) + 1;
    const size_t i00 = static_cast<size_t>(iy) * stride + static_cast<size_t>(ix);
    const float x00 = corner_x[i00], x10 = corner_x[i00 + 1];
    const float x01 = corner_x[i00 + stride], x11 = corner_x[i00 + stride + 1];
    const float y00 = corner_y[i00], y10 = corner_y[i00 + 1];
    const float y01 = corner_y[i00 + stride], y11 = corner_y[i00 + stride + 1];
    *nx = (x00 + (x10 - x00) * fx) + ((x01 + (x11 - x01) * fx) - (x00 + (x10 - x00) * fx)) * fy;
    *ny = (y00 + (y10 - y00) * fx) + ((y01 + (y11 - y01) * fx) - (y00 + (y10 - y00) * fx)) * fy;
    return *nx == *nx && *ny == *ny;  // NaN check
  }
};

}  // namespace anthesis::robot::sim::internal
