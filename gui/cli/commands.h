// The headless subcommands of `anthesis`. Each command lives in its own file
// (gui/cli/<name>_command.cc) and adds itself through one function declared here;
// RegisterAllCommands (commands.cc) calls them all, in the order `anthesis --help` lists them.
// Grouped commands (`bench vision`, `scene render`, `calib show`) receive their group's App.
#pragma once

#include <CLI/CLI.hpp>

namespace anthesis::cli {

void RegisterVersionCommand(CLI::App& app);

// 2D vision and the simulated scene (issue 2).
void RegisterSegmentCommand(CLI::App& app);
void RegisterDetectCommand(CLI::App& app);
void RegisterSceneRenderCommand(CLI::App& scene);  // `scene render`
void RegisterBenchSegmentRealCommand(CLI::App& bench);
void RegisterBenchVisionCommand(CLI::App& bench);
void RegisterDemoCommand(CLI::App& app);

// Depth and 3D localisation (issue 3).
void RegisterDisparityCommand(CLI::App& app);
void RegisterLocateCommand(CLI::App& app);
void RegisterBenchStereoCommand(CLI::App& bench);
void RegisterBenchLocateCommand(CLI::App& bench);

// Calibration (issue 4).
void RegisterCalibrateCommand(CLI::App& app);
void RegisterCalibShowCommand(CLI::App& calib);
void RegisterCalibConvertCommand(CLI::App& calib);
void RegisterCalibGantryCommand(CLI::App& calib);
void RegisterCalibHandEyeCommand(CLI::App& calib);
void RegisterBenchCalibrationCommand(CLI::App& bench);

// Rig: gantry, arm, emulators (issue 5).
void RegisterGantryCommand(CLI::App& app);
void RegisterArmCommand(CLI::App& app);
void RegisterSimCommand(CLI::App& app);

void RegisterAllCommands(CLI::App& app);

}  // namespace anthesis::cli
