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
  RegisterBenchSegmentRealCommand(*bench);
  RegisterBenchVisionCommand(*bench);
  RegisterDemoCommand(app);

  // Depth and 3D localisation (issue 3).
  RegisterDisparityCommand(app);
  RegisterLocateCommand(app);
  RegisterBenchStereoCommand(*bench);
  RegisterBenchLocateCommand(*bench);

  // Calibration (issue 4).
  RegisterCalibrateCommand(app);
  auto* calib = app.add_subcommand("calib", "Camera calibration files (show, convert: OpenCV and ROS) and camera-to-rig (gantry, handeye)");
  calib->require_subcommand(1);
  RegisterCalibShowCommand(*calib);
  RegisterCalibConvertCommand(*calib);
  RegisterCalibGantryCommand(*calib);
  RegisterCalibHandEyeCommand(*calib);
  RegisterBenchCalibrationCommand(*bench);

  // Rig: gantry, arm, emulators (issue 5).
  RegisterGantryCommand(app);
  RegisterArmCommand(app);
  RegisterSimCommand(app);

  RegisterVersionCommand(app);
  (void)bench;
  (void)scene;
}

}  // namespace anthesis::cli
