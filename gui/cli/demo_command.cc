// `anthesis demo [--species S] [--seed N] [--out DIR]`: the station's headless main job for
// now: renders a simulated scene, detects the flowers, prints what was found against the
// truth (flowers, orientation errors, pistil errors, timings) and writes the overlay PNG.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "calibration/base/timing.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/vision_eval.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"

namespace anthesis::cli {

namespace {

namespace fs = std::filesystem;

struct DemoArgs {
  std::string species = "cantaloupe";
  uint64_t seed = 1;
  std::string out = "anthesis-demo";
};

void RunDemo(const DemoArgs& args) {
  const std::string cmd = "demo";
  const vision::Species species = OrFail(cmd, vision::ParseSpecies(args.species));
  OrFail(cmd, EnsureDirectory(args.out));
  Stopwatch watch;
  const auto options = robot::sim::SceneOptions::ForSpecies(species);
  const auto world = OrFail(cmd, robot::sim::GenerateWorld(options, args.seed));
  const auto view = OrFail(cmd, robot::sim::RenderView(world, options.camera, world.framing_camera_from_world));
  const double render_ms = watch.ElapsedMs();
  VisionEvalOptions eval_options;
  eval_options.species = species;
  eval_options.methods = {};
  // The first call pays one-off costs (OpenCV's lazy set-up, first page faults); time the
  // steady state a running station sees, and say what the first call took.
  vision::DetectorOptions detector;
  detector.species = species;
  const double cold_ms = OrFail(cmd, vision::DetectFlowers(view.image, detector)).total_ms;
  const SceneEval eval = OrFail(cmd, EvaluateView(view, eval_options));

  const fs::path dir(args.out);
  const std::string image_path = (dir / "scene.png").string();
  const std::string overlay_path = (dir / "overlay.png").string();
  OrFail(cmd, WriteImage(image_path, view.image));
  OrFail(cmd, WriteImage(overlay_path, OrFail(cmd, TruthOverlay(view, eval.detection))));

  std::printf("Anthesis demo: simulated %s scene, seed %llu, %dx%d (rendered in %.0f ms)\n", args.species.c_str(),
              static_cast<unsigned long long>(args.seed), view.image.cols, view.image.rows, render_ms);
  std::printf("flowers: %d detected, %d in the scene, %d targets (mostly visible), %d of them found\n\n",
              eval.detections, static_cast<int>(view.truth.flowers.size()), eval.targets, eval.matched_targets);
  std::printf("%6s %6s %12s %12s %10s %10s %10s %8s\n", "truth", "IoU", "orient est", "orient true", "error",
              "pistil px", "tilt est", "tilt");
  for (const auto& f : eval.flowers) {
    const double est = f.orientation_est_deg > 180.0 ? f.orientation_est_deg - 360.0 : f.orientation_est_deg;
    std::printf("%6d %6.2f %12.1f %12.1f %10.1f %10.2f %10.1f %8.1f\n", f.truth_id, f.iou, est,
                f.orientation_true_deg, f.orientation_error_deg, f.pistil_error_px, f.tilt_est_deg, f.tilt_true_deg);
  }
  std::printf("\ntimings (ms, warm; the first call took %.1f):", cold_ms);
  for (const auto& t : eval.detect_timings) std::printf(" %s %.2f", t.stage.c_str(), t.ms);
  std::printf(" | detect total %.2f\n", eval.detect_ms);
  std::printf("written: %s, %s\n", image_path.c_str(), overlay_path.c_str());
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand("demo", "Render a simulated scene, detect the flowers, compare with the truth");
  cmd->add_option("--species", args->species, "cantaloupe or chrysanthemum")
      ->check(CLI::IsMember({"cantaloupe", "chrysanthemum"}))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Scene seed")->capture_default_str();
  cmd->add_option("--out", args->out, "Folder for scene.png and overlay.png")->capture_default_str();
  cmd->callback([args] { RunDemo(*args); });
}

}  // namespace anthesis::cli
