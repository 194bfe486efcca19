// Settings the operator changes in the station and finds again in the next session: overlay
// toggles, jog step, 3D view options, calibration board... Each field is also addressable by a
// dotted key ("camera.show_mask"), which is how the settings file, the scripts
// (`set key=camera.show_mask value=false`) and the state dump name it.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibration/base/expected.h"

namespace anthesis::gui {

struct Settings {
  // Interface.
  double ui_scale = 0.0;  // font and widget scale; 0 = follow the monitor's content scale

  // Camera panel: what the overlay draws on the live frame.
  std::string camera_source = "sim";  // "sim", "v4l2:/dev/videoN", "video:PATH", "folder:PATH"
  std::string species = "cantaloupe";  // "cantaloupe" (pollinating rig) or "chrysanthemum"
  bool detection_enabled = true;       // run flower detection on every new frame
  bool show_mask = true;               // segmentation mask tint
  bool show_contours = true;           // flower outlines
  bool show_ellipses = true;           // fitted AMS ellipses (centre B)
  bool show_pistils = true;            // pistil points A
  bool show_arrows = true;             // growth orientation arrows A->B
  bool show_stamens = true;            // stamen centroids (chrysanthemum)
  bool show_ids = true;                // flower ids
  bool show_scores = false;            // detection scores
  bool show_depth = false;             // show the disparity/depth view beside the frame
  double sim_seed = 1.0;               // simulated rig: the world's seed (plants, flowers, light)
  double sim_camera_fps = 15.0;        // simulated rig: frames per second the camera renders

  // 3D scene.
  bool scene_show_rig = true;           // gantry frame, carriage, arm, tool
  bool scene_show_frustums = true;      // camera frustums
  bool scene_show_point_cloud = true;   // points from the last depth map
  bool scene_show_flowers = true;       // flower markers, arrows, uncertainty ellipsoids
  bool scene_show_path = true;          // planned approach path
  bool scene_show_workspace = true;     // workspace and soft-limit boxes
  bool scene_show_grid = true;          // floor grid and world axes

  // Machine panel.
  double jog_step_mm = 1.0;          // step jog distance (gantry, mm)
  double jog_step_deg = 1.0;         // step jog angle (arm, degrees)
  double jog_feed_mm_min = 1200.0;   // jog feed rate (gantry, mm/min)
  double jog_feed_deg_min = 1800.0;  // jog feed rate (arm, deg/min)
  bool keyboard_jog = true;          // arrow keys / PageUp / PageDown jog the gantry

  // Calibration wizard.
  std::string calib_board = "9x6";      // inner corners, columns x rows
  double calib_square_mm = 25.0;        // chessboard square side
  std::string calib_model = "pinhole5"; // pinhole5 | pinhole8 | fisheye
  bool calib_auto_capture = false;      // capture a view when the board is held still
  double calib_working_distance_mm = 300.0;  // for the projection uncertainty map
};

// One settings field, reachable by its dotted key.
struct SettingField {
  std::string key;   // "camera.show_mask"
  std::string help;  // one line, for the settings panel and the scripts' documentation
  std::variant<bool Settings::*, double Settings::*, std::string Settings::*> member;
  double min = 0.0;  // numeric range (ignored for bool and string)
  double max = 0.0;
  std::vector<std::string> choices;  // allowed strings; empty = free text
};

// Every field, in the order the settings panel shows them.
const std::vector<SettingField>& SettingFields();
const SettingField* FindSettingField(const std::string& key);

// Parses `text` for the field's type and range and stores it. Errors name the key and what
// was expected ("camera.show_mask expects true or false, got 'maybe'").
Status SetSetting(Settings& settings, const std::string& key, const std::string& text);
// The field's value as the text SetSetting accepts.
Expected<std::string> GetSetting(const Settings& settings, const std::string& key);
// All settings as a JSON object {key: value}.
nlohmann::json SettingsToJson(const Settings& settings);

// The station's persistent file: an INI with [settings], [panels] and [layout] sections.
// Unknown keys are kept (so a newer file survives an older station) and bad values are
// reported, never fatal: the station starts with defaults for them.
struct IniFile {
  std::map<std::string, std::map<std::string, std::string>> sections;
};
Expected<IniFile> ReadIni(const std::filesystem::path& path);
std::string FormatIni(const IniFile& ini);
Status WriteIni(const std::filesystem::path& path, const IniFile& ini);

// The user's config folder for the station: $XDG_CONFIG_HOME/anthesis or ~/.config/anthesis.
std::filesystem::path DefaultConfigDir();

}  // namespace anthesis::gui
