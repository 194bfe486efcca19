#include "robot/sim/internal/ray_table.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "robot/sim/internal/parallel.h"

namespace anthesis::robot::sim::internal {

RayTable RayTable::Build(const calibration::CameraModel& camera, int threads) {
  RayTable table;
  table.width = camera.width;
  table.height = camera.height;
  const int cols = camera.width + 1, rows = camera.height + 1;
  const size_t count = static_cast<size_t>(cols) * static_cast<size_t>(rows);
  table.corner_x.resize(count);
  table.corner_y.resize(count);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  ParallelFor(rows, threads, [&](int j, int) {
    for (int i = 0; i < cols; ++i) {
      const Eigen::Vector2d distorted((i - 0.5 - camera.cx) / camera.fx,
                                      (j - 0.5 - camera.cy) / camera.fy);
      const Eigen::Vector2d n = camera.Undistort(distorted);
      // Keep only converged inversions (a polynomial lens can fold far outside the image).
      const bool ok = n.allFinite() && (camera.Distort(n) - distorted).norm() < 1e-7;
      const size_t k = static_cast<size_t>(j) * static_cast<size_t>(cols) + static_cast<size_t>(i);
      table.corner_x[k] = ok ? static_cast<float>(n.x()) : nan;
      table.corner_y[k] = ok ? static_cast<float>(n.y()) : nan;
    }
  });
  table.tiles_x = (camera.width + kTile - 1) / kTile;
  table.tiles_y = (camera.height + kTile - 1) / kTile;
  table.tiles.resize(static_cast<size_t>(table.tiles_x) * static_cast<size_t>(table.tiles_y));
  for (int ty = 0; ty < table.tiles_y; ++ty) {
    for (int tx = 0; tx < table.tiles_x; ++tx) {
      TileBounds b{std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                   std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                   false};
      const int i1 = std::min((tx + 1) * kTile, camera.width);
      const int j1 = std::min((ty + 1) * kTile, camera.height);
      for (int j = ty * kTile; j <= j1; ++j) {
        for (int i = tx * kTile; i <= i1; ++i) {
          const size_t k = static_cast<size_t>(j) * static_cast<size_t>(cols) + static_cast<size_t>(i);
          const float x = table.corner_x[k], y = table.corner_y[k];
          if (!(x == x) || !(y == y)) continue;
          b.x_lo = std::min(b.x_lo, x);
          b.x_hi = std::max(b.x_hi, x);
          b.y_lo = std::min(b.y_lo, y);
          b.y_hi = std::max(b.y_hi, y);
          b.valid = true;
        }
      }
      table.tiles[static_cast<size_t>(ty * table.tiles_x + tx)] = b;
    }
  }
  return table;
}

}  // namespace anthesis::robot::sim::internal
