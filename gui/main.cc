// The `anthesis` entry point: headless subcommands (gui/cli/) or, with no subcommand, the
// station GUI (gui/station.h). Subcommands never open a window or initialise GLFW.
#include <malloc.h>

#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#ifdef ANTHESIS_HAVE_GUI
#include "gui/station.h"
#endif

int main(int argc, char** argv) {
  // Frame-sized buffers (0.3-1.2 MB) are allocated and freed on every frame. By default glibc
  // maps them fresh or trims them back to the OS, so each frame pays hundreds of page faults
  // (measured: best chrysanthemum segmentation 8.4 ms instead of 1.5 ms on 640x480). Keep them.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);  // glibc's maximum on 64-bit
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
  CLI::App app{"Anthesis: operator and calibration station for flower robots.\n"
               "Without a subcommand it opens the station (on the simulated rig unless --rig is given).",
               "anthesis"};
  app.require_subcommand(0, 1);
#ifdef ANTHESIS_HAVE_GUI
  anthesis::gui::StationOptions station;
  anthesis::gui::AddStationOptions(app, station);
#endif
  anthesis::cli::RegisterAllCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a command failed; it has printed its one-line error
  } catch (const CLI::ParseError& e) {
    // --help goes to stdout with code 0; usage errors get the bad-input code.
    const int code = app.exit(e);
    return code == 0 ? 0 : anthesis::cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "anthesis: internal error: " << e.what() << std::endl;
    return anthesis::cli::kExitFailure;
  }
  if (!app.get_subcommands().empty()) {
#ifdef ANTHESIS_HAVE_GUI
    if (anthesis::gui::AnyStationOption(app)) {
      std::cerr << "anthesis: error: station options (--offscreen, --script, ...) apply only without a subcommand"
                << std::endl;
      return anthesis::cli::kExitBadInput;
    }
#endif
    return 0;
  }
#ifdef ANTHESIS_HAVE_GUI
  try {
    return anthesis::gui::RunStation(station);
  } catch (const std::exception& e) {
    std::cerr << "anthesis: internal error in the station: " << e.what() << std::endl;
    return anthesis::cli::kExitFailure;
  }
#else
  std::cout << app.help() << "\n(this build has no station GUI: configure with -DANTHESIS_BUILD_GUI=ON)\n"
            << std::flush;
  return 0;
#endif
}
