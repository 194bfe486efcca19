// Between sessions: settings, panel visibility and the layout go to
// <config dir>/anthesis.ini (the window's size and position too). Bad values in the file are
// reported as warnings and replaced by defaults; the station always starts.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "gui/app/app_state.h"
#include "gui/app/controller.h"
#include "gui/app/settings.h"

namespace anthesis::gui {

// The window's placement, remembered with the layout.
struct WindowPlacement {
  int width = 1400;
  int height = 900;
  int x = -1;  // -1: let the window manager place it
  int y = -1;
  bool maximized = false;
};

std::filesystem::path StationIniPath(const std::filesystem::path& config_dir);

// Reads the file into the state; returns the warnings for bad entries (also the window's).
// A missing file is not a warning (first start).
std::vector<std::string> LoadStationIni(const std::filesystem::path& config_dir,
                                        const std::vector<PanelInfo>& panels,
                                        AppState& state);
// The window's remembered placement (read before the window opens); defaults for bad entries.
WindowPlacement LoadWindowPlacement(const std::filesystem::path& config_dir);

IniFile StationIni(const AppState& state, const WindowPlacement& placement);
Status SaveStationIni(const std::filesystem::path& config_dir,
                      const AppState& state,
                      const WindowPlacement& placement);

}  // namespace anthesis::gui
