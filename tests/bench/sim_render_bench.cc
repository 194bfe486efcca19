// The simulated camera: one 640x480 frame of a generated greenhouse scene through paper C's
// lens, full pipeline (shadow map, ray casting, edge supersampling, noise and blur, ground
// truth), as the rig's live simulated camera renders it. Arg 0 = species (0 cantaloupe,
// 1 chrysanthemum), arg 1 = threads (0 = all cores). Frames cycle over 8 seeds so the figure is
// an average over scenes; real time is the figure to read (the work is multi-threaded).
#include <benchmark/benchmark.h>

#include <vector>

#include "robot/sim/chessboard_scene.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"

namespace anthesis::robot::sim {
namespace {

void BM_SimRenderFrame(benchmark::State& state) {
  const auto species = state.range(0) == 0 ? vision::Species::kCantaloupe : vision::Species::kChrysanthemum;
  const SceneOptions options = SceneOptions::ForSpecies(species);
  std::vector<World> worlds;
  for (uint64_t seed = 1; seed <= 8; ++seed) worlds.push_back(*GenerateWorld(options, seed));
  RenderOptions render_options;
  render_options.threads = static_cast<int>(state.range(1));
  const SceneRenderer renderer = *SceneRenderer::Create(options.camera, render_options);
  size_t i = 0;
  for (auto _ : state) {
    const World& world = worlds[i++ % worlds.size()];
    auto view = renderer.Render(world, world.framing_camera_from_world);
    benchmark::DoNotOptimize(view->image.data);
  }
  state.SetLabel(vision::SpeciesName(species));
}
BENCHMARK(BM_SimRenderFrame)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"species", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SimRenderChessboardView(benchmark::State& state) {
  const auto camera = calibration::CameraModel::PaperC();
  const World world = *MakeChessboardWorld(ChessboardSceneOptions{}, 1);
  const Rigid3 pose = *SampleChessboardCameraPose(camera, *world.chessboard, {}, 1);
  const SceneRenderer renderer = *SceneRenderer::Create(camera);
  for (auto _ : state) {
    auto view = renderer.Render(world, pose);
    benchmark::DoNotOptimize(view->image.data);
  }
}
BENCHMARK(BM_SimRenderChessboardView)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SimGenerateWorld(benchmark::State& state) {
  const SceneOptions options = SceneOptions::ForSpecies(
      state.range(0) == 0 ? vision::Species::kCantaloupe : vision::Species::kChrysanthemum);
  uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(GenerateWorld(options, ++seed)->flowers.size());
}
BENCHMARK(BM_SimGenerateWorld)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace anthesis::robot::sim
