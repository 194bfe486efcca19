// Camera model: cost of the iterative undistortion every back-projection pays.
#include <benchmark/benchmark.h>

#include "calibration/camera_model.h"

namespace anthesis::calibration {
namespace {

void BM_CameraUndistortPixel(benchmark::State& state) {
  const CameraModel camera = CameraModel::PaperC();
  double u = 0;
  for (auto _ : state) {
    u = u > 600 ? 10 : u + 7.3;
    benchmark::DoNotOptimize(camera.PixelRay({u, 200.0}));
  }
}
BENCHMARK(BM_CameraUndistortPixel);

}  // namespace
}  // namespace anthesis::calibration
