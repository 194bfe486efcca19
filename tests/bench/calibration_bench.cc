// Calibration engine speed (issue 4 floors: detection <= 30 ms per 640x480 view, the solve of
// 25 views <= 1 s including the Ceres refinement):
//   build/bin/anthesis_benchmarks --benchmark_filter=Calibration
// Accuracy floors are measured by `anthesis bench calib`. CPU time is the whole process (OpenCV
// and Ceres use both cores); on a loaded machine it is the better measure of the work.
#include <cstdlib>
#include <filesystem>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/calibration_job.h"
#include "calibration/chessboard.h"
#include "calibration/mono_calibration.h"
#include "calibration/stereo_calibration.h"
#include "calibration/synthetic_views.h"
#include "robot/sim/chessboard_scene.h"
#include "robot/sim/renderer.h"

namespace anthesis::calibration {
namespace {

const ChessboardSpec kBoard{9, 6, 25.0};

// Ten 640x480 views of the board from the scene renderer (ray-cast, sensor noise).
const std::vector<cv::Mat>& RenderedViews() {
  static const std::vector<cv::Mat> views = [] {
    namespace sim = anthesis::robot::sim;
    std::vector<cv::Mat> out;
    const CameraModel camera = CameraModel::PaperC();
    const sim::World world = *sim::MakeChessboardWorld(sim::ChessboardSceneOptions{}, 3);
    const sim::SceneRenderer renderer = *sim::SceneRenderer::Create(camera);
    for (uint64_t seed = 1; out.size() < 10 && seed < 100; ++seed) {
      auto pose = sim::SampleChessboardCameraPose(camera, *world.chessboard, {}, seed);
      if (!pose.ok()) continue;
      auto view = renderer.Render(world, *pose);
      if (view.ok()) out.push_back(view->image);
    }
    return out;
  }();
  return views;
}

void BM_CalibrationDetectChessboard640x480(benchmark::State& state) {
  const std::vector<cv::Mat>& views = RenderedViews();
  DetectionOptions options;
  options.full_resolution_retry = state.range(0) != 0;
  size_t i = 0;
  int found = 0;
  for (auto _ : state) {
    auto d = DetectChessboard(views[i++ % views.size()], kBoard, options);
    found += d.ok() && d->found;
  }
  state.counters["found_fraction"] = static_cast<double>(found) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_CalibrationDetectChessboard640x480)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

// No board in view: what a live preview pays on most frames (the session's setting).
void BM_CalibrationDetectNoBoard640x480(benchmark::State& state) {
  const cv::Mat empty = RenderedViews().front()(cv::Rect(0, 0, 160, 120)).clone();
  cv::Mat frame;
  cv::resize(empty, frame, cv::Size(640, 480));
  DetectionOptions options;
  options.full_resolution_retry = false;
  for (auto _ : state) benchmark::DoNotOptimize(DetectChessboard(frame, kBoard, options)->found);
}
BENCHMARK(BM_CalibrationDetectNoBoard640x480)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

// The real 640x512 views, when $ANTHESIS_DATA_DIR/chessboard-stereo is present.
void BM_CalibrationDetectRealView(benchmark::State& state) {
  const char* root = std::getenv("ANTHESIS_DATA_DIR");
  const std::filesystem::path dir = std::filesystem::path(root != nullptr ? root : "../shared/data") / "chessboard-stereo";
  if (!std::filesystem::is_directory(dir)) {
    state.SkipWithError("no chessboard-stereo data (set ANTHESIS_DATA_DIR)");
    return;
  }
  std::vector<cv::Mat> images;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    images.push_back(cv::imread((dir / name).string(), cv::IMREAD_GRAYSCALE));
  }
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(DetectChessboard(images[i++ % images.size()], ChessboardSpec{9, 6, 1.0})->found);
}
BENCHMARK(BM_CalibrationDetectRealView)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

std::vector<BoardObservation> SyntheticObservations(int count, LensModel lens) {
  CameraModel camera = CameraModel::PaperC();
  camera.lens = lens;
  if (lens == LensModel::kPinhole8) camera.distortion = {0.1, -0.2, 0.001, -0.002, 0.05, 0.02, -0.01, 0.005};
  if (lens == LensModel::kFisheye) {
    camera.fx = camera.fy = 420;
    camera.distortion = {0.05, -0.02, 0.004, -0.001};
  }
  SyntheticViewOptions options;
  options.view_count = count;
  options.corner_noise_px = 0.2;
  options.seed = 5;
  const auto views = MakeSyntheticViews(camera, kBoard, options);  // kept alive for the loop
  std::vector<BoardObservation> out;
  for (const SyntheticView& v : *views) out.push_back(v.observation);
  return out;
}

// OpenCV's initial estimate + robust Ceres bundle adjustment + outlier rounds + final solve +
// covariance, for 25 views.
void BM_CalibrationSolve25Views(benchmark::State& state) {
  const LensModel lens = static_cast<LensModel>(state.range(0));
  const std::vector<BoardObservation> views = SyntheticObservations(25, lens);
  SolveOptions options;
  options.lens = lens;
  for (auto _ : state) benchmark::DoNotOptimize(CalibrateMono(views, options)->rms_px);
  state.SetLabel(LensModelName(lens));
}
BENCHMARK(BM_CalibrationSolve25Views)
    ->Arg(static_cast<int>(LensModel::kPinhole5))
    ->Arg(static_cast<int>(LensModel::kPinhole8))
    ->Arg(static_cast<int>(LensModel::kFisheye))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()->MeasureProcessCPUTime();

// The solve plus its report: 5-fold cross-validation, view removal effects, uncertainty map,
// plain OpenCV on the same corners.
void BM_CalibrationFullReport25Views(benchmark::State& state) {
  const std::vector<BoardObservation> views = SyntheticObservations(25, LensModel::kPinhole5);
  for (auto _ : state) benchmark::DoNotOptimize(RunMonoCalibration(views, CalibrationJobOptions{})->total_ms);
}
BENCHMARK(BM_CalibrationFullReport25Views)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->Iterations(3);

void BM_CalibrationStereo20Pairs(benchmark::State& state) {
  const CameraModel camera = CameraModel::PaperC();
  SyntheticViewOptions options;
  options.view_count = 20;
  options.max_fill = 0.6;
  const auto pairs = *MakeSyntheticStereoPairs(camera, camera, Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-48.5, 0, 0)),
                                                kBoard, options);
  for (auto _ : state) benchmark::DoNotOptimize(CalibrateStereo(pairs)->rms_px);
}
BENCHMARK(BM_CalibrationStereo20Pairs)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace
}  // namespace anthesis::calibration
