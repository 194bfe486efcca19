#include "gui/app/persistence.h"

#include <cstdlib>

namespace anthesis::gui {

namespace fs = std::filesystem;

namespace {

bool ParseInt(const std::string& text, int* out) {
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || value < -100000 || value > 100000) {
    return false;
  }
  *out = static_cast<int>(value);
  return true;
}

bool ParseFraction(const std::string& text, double lo, double hi, double* out) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !(value >= lo && value <= hi)) return false;
  *out = value;
  return true;
}

}  // namespace

fs::path StationIniPath(const fs::path& config_dir) { return config_dir / "anthesis.ini"; }

std::vector<std::string> LoadStationIni(const fs::path& config_dir,
                                        const std::vector<PanelInfo>& panels,
                                        AppState& state) {
  std::vector<std::string> warnings;
  const fs::path path = StationIniPath(config_dir);
  std::error_code ec;
  if (!fs::exists(path, ec)) return warnings;
  auto ini = ReadIni(path);
  if (!ini.ok()) {
    warnings.push_back("settings file ignored: " + ini.error().message);
    return warnings;
  }
  const std::string where = path.filename().string();
  if (auto it = ini->sections.find("settings"); it != ini->sections.end()) {
    for (const auto& [key, value] : it->second) {
      const Status status = SetSetting(state.settings, key, value);
      if (!status.ok()) warnings.push_back(where + ": " + status.error().message);
    }
  }
  if (auto it = ini->sections.find("panels"); it != ini->sections.end()) {
    for (const auto& [key, value] : it->second) {
      // "<id>.visible = true" and "<id>.area = right"
      const auto dot = key.rfind('.');
      const std::string id = key.substr(0, dot);
      const bool known = std::any_of(panels.begin(), panels.end(),
                                     [&](const PanelInfo& p) { return p.id == id; });
      if (!known || dot == std::string::npos) {
        warnings.push_back(where + ": unknown panel entry '" + key + "'");
        continue;
      }
      const std::string field = key.substr(dot + 1);
      if (field == "visible" && (value == "true" || value == "false")) {
        state.panels[id].visible = value == "true";
      } else if (field == "area" && ParseDockArea(value).ok()) {
        state.panels[id].area = *ParseDockArea(value);
      } else {
        warnings.push_back(where + ": bad panel entry '" + key + " = " + value + "'");
      }
    }
  }
  if (auto it = ini->sections.find("layout"); it != ini->sections.end()) {
    for (const auto& [key, value] : it->second) {
      bool ok = true;
      if (key == "left_fraction") {
        ok = ParseFraction(value, 0.2, 0.8, &state.layout.left_fraction);
      } else if (key == "top_fraction") {
        ok = ParseFraction(value, 0.2, 0.9, &state.layout.top_fraction);
      } else if (key.rfind("front.", 0) == 0) {
        const auto area = ParseDockArea(key.substr(6));
        ok = area.ok() && state.panels.count(value) > 0;
        if (ok) state.layout.front_panel[*area] = value;
      } else {
        ok = false;
      }
      if (!ok) warnings.push_back(where + ": bad layout entry '" + key + " = " + value + "'");
    }
  }
  if (auto it = ini->sections.find("window"); it != ini->sections.end()) {
    for (const auto& [key, value] : it->second) {
      int number = 0;
      const bool ok = (key == "width" && ParseInt(value, &number) && number >= 320) ||
                      (key == "height" && ParseInt(value, &number) && number >= 240) ||
                      ((key == "x" || key == "y") && ParseInt(value, &number)) ||
                      (key == "maximized" && (value == "true" || value == "false"));
      if (!ok) warnings.push_back(where + ": bad window entry '" + key + " = " + value + "'");
    }
  }
  return warnings;
}

WindowPlacement LoadWindowPlacement(const fs::path& config_dir) {
  WindowPlacement placement;
  std::error_code ec;
  const fs::path path = StationIniPath(config_dir);
  if (!fs::exists(path, ec)) return placement;
  auto ini = ReadIni(path);
  if (!ini.ok()) return placement;
  const auto it = ini->sections.find("window");
  if (it == ini->sections.end()) return placement;
  for (const auto& [key, value] : it->second) {
    WindowPlacement parsed = placement;
    bool ok = true;
    if (key == "width") {
      ok = ParseInt(value, &parsed.width) && parsed.width >= 320;
    } else if (key == "height") {
      ok = ParseInt(value, &parsed.height) && parsed.height >= 240;
    } else if (key == "x") {
      ok = ParseInt(value, &parsed.x);
    } else if (key == "y") {
      ok = ParseInt(value, &parsed.y);
    } else if (key == "maximized") {
      ok = value == "true" || value == "false";
      parsed.maximized = value == "true";
    }
    if (ok) placement = parsed;  // bad entries keep the defaults (LoadStationIni warns)
  }
  return placement;
}

IniFile StationIni(const AppState& state, const WindowPlacement& placement) {
  IniFile ini;
  auto& settings = ini.sections["settings"];
  for (const auto& field : SettingFields()) settings[field.key] = *GetSetting(state.settings, field.key);
  auto& panels = ini.sections["panels"];
  for (const auto& [id, panel] : state.panels) {
    panels[id + ".visible"] = panel.visible ? "true" : "false";
    panels[id + ".area"] = DockAreaName(panel.area);
  }
  auto& layout = ini.sections["layout"];
  layout["left_fraction"] = std::to_string(state.layout.left_fraction);
  layout["top_fraction"] = std::to_string(state.layout.top_fraction);
  for (const auto& [area, id] : state.layout.front_panel) {
    layout[std::string("front.") + DockAreaName(area)] = id;
  }
  auto& window = ini.sections["window"];
  window["width"] = std::to_string(placement.width);
  window["height"] = std::to_string(placement.height);
  window["x"] = std::to_string(placement.x);
  window["y"] = std::to_string(placement.y);
  window["maximized"] = placement.maximized ? "true" : "false";
  return ini;
}

Status SaveStationIni(const fs::path& config_dir, const AppState& state, const WindowPlacement& placement) {
  return WriteIni(StationIniPath(config_dir), StationIni(state, placement));
}

}  // namespace anthesis::gui
