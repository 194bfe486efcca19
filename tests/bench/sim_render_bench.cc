// The simulated camera: one 640x480 frame of a generated greenhouse scene through paper C's
// lens, full pipeline (shadow map, ray casting, edge supersampling, noise and blur, ground
// truth). Arg species: 0 cantaloupe, 1 chrysanthemum; arg threads: 0 = all cores. Frames cycle
// over 8 seeds, so the figure is an average over scenes. Read the real time (the work is
// multi-threaded); the counter cpu_ms is the CPU time of all threads per frame, which says what a
// frame costs when the machine is shared (real time on n free cores ~ cpu_ms / n).
#include <benchmark/benchmark.h>

#include <ctime>
#include <vector>

#include "robot/sim/chessboard_scene.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"

namespace anthesis::robot::sim {
namespace {

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

vision::Species SpeciesArg(const benchmark::State& state) {
  return state.range(0) == 0 ? vision::Species::kCantaloupe : vision::Species::kChrysanthemum;
}

std::vector<World> Worlds(const SceneOptions& options) {
  std::vector<World> worlds;
  for (uint64_t seed = 1; seed <= 8; ++seed) worlds.push_back(*GenerateWorld(options, seed));
  return worlds;
}

// Render(world, pose): what `anthesis scene render` does per view.
void BM_SimRenderFrame(benchmark::State& state) {
  const SceneOptions options = SceneOptions::ForSpecies(SpeciesArg(state));
  const std::vector<World> worlds = Worlds(options);
  RenderOptions render_options;
  render_options.threads = static_cast<int>(state.range(1));
  const SceneRenderer renderer = *SceneRenderer::Create(options.camera, render_options);
  size_t i = 0;
  const double cpu0 = ProcessCpuMs();
  for (auto _ : state) {
    const World& world = worlds[i++ % worlds.size()];
    auto view = renderer.Render(world, world.framing_camera_from_world);
    benchmark::DoNotOptimize(view->image.data);
  }
  state.counters["cpu_ms"] = (ProcessCpuMs() - cpu0) / static_cast<double>(state.iterations());
  state.SetLabel(vision::SpeciesName(SpeciesArg(state)));
}
BENCHMARK(BM_SimRenderFrame)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"species", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The live simulated camera: one prepared world, the camera moving along the row (new pose
// every frame), all cores.
void BM_SimLiveCameraFrame(benchmark::State& state) {
  const SceneOptions options = SceneOptions::ForSpecies(SpeciesArg(state));
  const World world = *GenerateWorld(options, 3);
  const SceneRenderer renderer = *SceneRenderer::Create(options.camera);
  const PreparedScene prepared = *renderer.Prepare(world);
  const Rigid3 start = world.framing_camera_from_world;
  int frame = 0;
  const double cpu0 = ProcessCpuMs();
  for (auto _ : state) {
    const Eigen::Vector3d move(2.0 * (frame++ % 20), 0, 0);  // 2 mm per frame, back and forth
    const Rigid3 pose(start.rotation, start.translation - start.rotation * move);
    auto view = renderer.Render(prepared, pose);
    benchmark::DoNotOptimize(view->image.data);
  }
  state.counters["cpu_ms"] = (ProcessCpuMs() - cpu0) / static_cast<double>(state.iterations());
  state.SetLabel(vision::SpeciesName(SpeciesArg(state)));
}
BENCHMARK(BM_SimLiveCameraFrame)->Arg(0)->Arg(1)->ArgName("species")->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SimRenderChessboardView(benchmark::State& state) {
  const auto camera = calibration::CameraModel::PaperC();
  const World world = *MakeChessboardWorld(ChessboardSceneOptions{}, 1);
  const Rigid3 pose = *SampleChessboardCameraPose(camera, *world.chessboard, {}, 1);
  const SceneRenderer renderer = *SceneRenderer::Create(camera);
  const double cpu0 = ProcessCpuMs();
  for (auto _ : state) {
    auto view = renderer.Render(world, pose);
    benchmark::DoNotOptimize(view->image.data);
  }
  state.counters["cpu_ms"] = (ProcessCpuMs() - cpu0) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SimRenderChessboardView)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SimGenerateWorld(benchmark::State& state) {
  const SceneOptions options = SceneOptions::ForSpecies(SpeciesArg(state));
  uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(GenerateWorld(options, ++seed)->flowers.size());
}
BENCHMARK(BM_SimGenerateWorld)->Arg(0)->Arg(1)->ArgName("species")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace anthesis::robot::sim
