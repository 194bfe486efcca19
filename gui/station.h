// The station GUI's entry point, called by `anthesis` when no subcommand is given. This header
// includes nothing of GLFW, ImGui or VTK, so main.cc stays free of them and headless
// subcommands never touch a display.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace anthesis::gui {

struct StationOptions {
  bool offscreen = false;   // hidden window; runs --script, writes screenshots and dumps
  std::string script;       // off-screen script (docs/gui.md)
  std::string out_dir;      // where screenshots, dumps and summary.json go
  int bench_frames = 0;     // after the script, time this many frames (p50/p95 in summary.json)
  std::string rig_profile;  // hardware rig profile; empty = the simulated rig
  std::string config_dir;   // settings folder; default ~/.config/anthesis (none off-screen)
  std::string size;         // window size WxH (off-screen default 1280x800)
  double timeout_s = 900.0; // off-screen: give up (exit 1) after this long in all
  double sim_speed = 1.0;   // simulated rig: emulator time scale (tests run it faster)
};

// Adds the station's options to the top-level app (they apply when no subcommand is given).
void AddStationOptions(CLI::App& app, StationOptions& options);
// True when any station option was given (they make no sense with a subcommand).
bool AnyStationOption(const CLI::App& app);

// Opens the station and runs until it is closed (or, off-screen, until the script ends).
// Returns the process exit code: 0 ok, 1 a script step or the station failed, 2 bad options
// or a bad script (with a one-line message on stderr).
int RunStation(const StationOptions& options);

}  // namespace anthesis::gui
