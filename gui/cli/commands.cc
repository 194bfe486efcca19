#include "gui/cli/commands.h"

namespace anthesis::cli {

void RegisterAllCommands(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Measure accuracy and speed against ground truth");
  bench->require_subcommand(1);
  auto* scene = app.add_subcommand("scene", "The simulated world: render views with ground truth");
  scene->require_subcommand(1);

  // 2D vision and the simulated scene (issue 2).
  RegisterSegmentCommand(app);
  RegisterDetectCommand(app);
  RegisterSceneRenderCommand(*scene);

  // Depth and 3D localisation (issue 3).
  RegisterDisparityCommand(app);
  RegisterLocateCommand(app);
  RegisterBenchStereoCommand(*bench);
  RegisterBenchLocateCommand(*bench);

  // Calibration (issue 4).

  // Rig: gantry, arm, emulators (issue 5).

  RegisterVersionCommand(app);
  (void)bench;
  (void)scene;
}

}  // namespace anthesis::cli
