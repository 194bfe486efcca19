#include "gui/app/settings.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace anthesis::gui {

namespace fs = std::filesystem;

namespace {

SettingField Bool(std::string key, bool Settings::*member, std::string help) {
  return SettingField{std::move(key), std::move(help), member, 0.0, 0.0, {}};
}
SettingField Number(std::string key, double Settings::*member, double min, double max,
                    std::string help) {
  return SettingField{std::move(key), std::move(help), member, min, max, {}};
}
SettingField Text(std::string key, std::string Settings::*member, std::vector<std::string> choices,
                  std::string help) {
  return SettingField{std::move(key), std::move(help), member, 0.0, 0.0, std::move(choices)};
}

std::string Trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

std::string FormatNumber(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

}  // namespace

const std::vector<SettingField>& SettingFields() {
  static const std::vector<SettingField> fields = {
      Number("ui.scale", &Settings::ui_scale, 0.0, 4.0,
             "font and widget scale (0 = follow the monitor)"),
      Text("camera.source", &Settings::camera_source, {},
           "camera source: sim, v4l2:/dev/videoN, video:PATH or folder:PATH"),
      Text("camera.species", &Settings::species, {"cantaloupe", "chrysanthemum"},
           "which flowers the detector looks for"),
      Bool("camera.detection", &Settings::detection_enabled, "run detection on every new frame"),
      Bool("camera.show_mask", &Settings::show_mask, "tint the segmentation mask"),
      Bool("camera.show_contours", &Settings::show_contours, "draw flower outlines"),
      Bool("camera.show_ellipses", &Settings::show_ellipses, "draw the fitted ellipses"),
      Bool("camera.show_pistils", &Settings::show_pistils, "mark pistil points A"),
      Bool("camera.show_arrows", &Settings::show_arrows, "draw growth orientation arrows"),
      Bool("camera.show_stamens", &Settings::show_stamens, "mark stamen centroids"),
      Bool("camera.show_ids", &Settings::show_ids, "label flowers with their ids"),
      Bool("camera.show_scores", &Settings::show_scores, "label flowers with their scores"),
      Bool("camera.show_depth", &Settings::show_depth, "show the disparity/depth view"),
      Number("sim.seed", &Settings::sim_seed, 0.0, 1e9, "simulated rig: seed of the world (plants, flowers, light)"),
      Number("sim.camera_fps", &Settings::sim_camera_fps, 1.0, 60.0, "simulated rig: camera frames per second"),
      Bool("scene.show_rig", &Settings::scene_show_rig, "gantry, carriage, arm and tool"),
      Bool("scene.show_frustums", &Settings::scene_show_frustums, "camera frustums"),
      Bool("scene.show_point_cloud", &Settings::scene_show_point_cloud,
           "point cloud from the last depth map"),
      Bool("scene.show_flowers", &Settings::scene_show_flowers, "flower markers"),
      Bool("scene.show_path", &Settings::scene_show_path, "planned approach path"),
      Bool("scene.show_workspace", &Settings::scene_show_workspace,
           "workspace and soft-limit boxes"),
      Bool("scene.show_grid", &Settings::scene_show_grid, "floor grid and world axes"),
      Number("machine.jog_step_mm", &Settings::jog_step_mm, 0.001, 1000.0,
             "gantry step jog distance in mm"),
      Number("machine.jog_step_deg", &Settings::jog_step_deg, 0.001, 360.0,
             "arm step jog angle in degrees"),
      Number("machine.jog_feed_mm_min", &Settings::jog_feed_mm_min, 1.0, 100000.0,
             "gantry jog feed in mm/min"),
      Number("machine.jog_feed_deg_min", &Settings::jog_feed_deg_min, 1.0, 100000.0,
             "arm jog feed in deg/min"),
      Bool("machine.keyboard_jog", &Settings::keyboard_jog,
           "arrow keys and PageUp/PageDown jog the gantry while held"),
      Text("calibration.board", &Settings::calib_board, {},
           "chessboard inner corners as COLSxROWS, e.g. 9x6"),
      Number("calibration.square_mm", &Settings::calib_square_mm, 0.01, 1000.0,
             "chessboard square side in mm"),
      Text("calibration.model", &Settings::calib_model, {"pinhole5", "pinhole8", "fisheye"},
           "lens model to solve for"),
      Bool("calibration.auto_capture", &Settings::calib_auto_capture,
           "capture a view when the board is held still"),
      Number("calibration.working_distance_mm", &Settings::calib_working_distance_mm, 10.0,
             10000.0, "working distance of the projection uncertainty map in mm"),
  };
  return fields;
}

const SettingField* FindSettingField(const std::string& key) {
  for (const auto& field : SettingFields()) {
    if (field.key == key) return &field;
  }
  return nullptr;
}

Status SetSetting(Settings& settings, const std::string& key, const std::string& raw) {
  const SettingField* field = FindSettingField(key);
  if (field == nullptr) return MakeError(ErrorCode::kNotFound, "unknown setting '" + key + "'");
  const std::string text = Trim(raw);
  if (auto* b = std::get_if<bool Settings::*>(&field->member)) {
    if (text == "true" || text == "1" || text == "on" || text == "yes") {
      settings.**b = true;
    } else if (text == "false" || text == "0" || text == "off" || text == "no") {
      settings.**b = false;
    } else {
      return MakeError(ErrorCode::kInvalidArgument,
                       key + " expects true or false, got '" + text + "'");
    }
    return Status::Ok();
  }
  if (auto* d = std::get_if<double Settings::*>(&field->member)) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
      return MakeError(ErrorCode::kInvalidArgument, key + " expects a number, got '" + text + "'");
    }
    if (value < field->min || value > field->max) {
      return MakeError(ErrorCode::kInvalidArgument, key + " must be within [" +
                                                        FormatNumber(field->min) + ", " +
                                                        FormatNumber(field->max) + "], got " + text);
    }
    settings.**d = value;
    return Status::Ok();
  }
  auto* s = std::get_if<std::string Settings::*>(&field->member);
  if (!field->choices.empty() &&
      std::find(field->choices.begin(), field->choices.end(), text) == field->choices.end()) {
    std::string allowed;
    for (const auto& c : field->choices) allowed += (allowed.empty() ? "" : ", ") + c;
    return MakeError(ErrorCode::kInvalidArgument,
                     key + " expects one of " + allowed + ", got '" + text + "'");
  }
  settings.**s = text;
  return Status::Ok();
}

Expected<std::string> GetSetting(const Settings& settings, const std::string& key) {
  const SettingField* field = FindSettingField(key);
  if (field == nullptr) return MakeError(ErrorCode::kNotFound, "unknown setting '" + key + "'");
  if (auto* b = std::get_if<bool Settings::*>(&field->member)) {
    return std::string(settings.**b ? "true" : "false");
  }
  if (auto* d = std::get_if<double Settings::*>(&field->member)) return FormatNumber(settings.**d);
  return settings.*std::get<std::string Settings::*>(field->member);
}

nlohmann::json SettingsToJson(const Settings& settings) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& field : SettingFields()) {
    std::visit([&](auto member) { out[field.key] = settings.*member; }, field.member);
  }
  return out;
}

Expected<IniFile> ReadIni(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return MakeError(ErrorCode::kNotFound, "cannot open '" + path.string() + "'");
  IniFile ini;
  std::string section;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string text = Trim(line);
    if (text.empty() || text[0] == '#' || text[0] == ';') continue;
    if (text.front() == '[') {
      if (text.back() != ']' || text.size() < 3) {
        return MakeError(ErrorCode::kParseError, path.string() + ":" + std::to_string(number) +
                                                     ": malformed section header '" + text + "'");
      }
      section = Trim(text.substr(1, text.size() - 2));
      ini.sections[section];
      continue;
    }
    const auto eq = text.find('=');
    if (eq == std::string::npos || section.empty()) {
      return MakeError(ErrorCode::kParseError, path.string() + ":" + std::to_string(number) +
                                                   ": expected 'key = value' inside a section");
    }
    ini.sections[section][Trim(text.substr(0, eq))] = Trim(text.substr(eq + 1));
  }
  return ini;
}

std::string FormatIni(const IniFile& ini) {
  std::ostringstream out;
  out << "# Anthesis station settings and layout; written on exit, safe to edit.\n";
  for (const auto& [section, entries] : ini.sections) {
    out << "\n[" << section << "]\n";
    for (const auto& [key, value] : entries) out << key << " = " << value << "\n";
  }
  return out.str();
}

Status WriteIni(const fs::path& path, const IniFile& ini) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  // Temporary file and rename: a crash while writing never loses the previous settings.
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) return MakeError(ErrorCode::kIoError, "cannot write '" + tmp.string() + "'");
    out << FormatIni(ini);
    if (!out) return MakeError(ErrorCode::kIoError, "cannot write '" + tmp.string() + "'");
  }
  fs::rename(tmp, path, ec);
  if (ec) return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "': " + ec.message());
  return Status::Ok();
}

fs::path DefaultConfigDir() {
  if (const char* xdg = std::getenv("XDG_CONFIG_HOME"); xdg != nullptr && *xdg != '\0') {
    return fs::path(xdg) / "anthesis";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return fs::path(home) / ".config" / "anthesis";
  }
  return fs::current_path() / ".anthesis";
}

}  // namespace anthesis::gui
