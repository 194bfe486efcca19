// The station's typed actions: everything a button, a key or a script can ask for. Panels post
// them, the Controller applies them on the UI thread; the off-screen scripts post the very
// same structs, parsed from a line such as `jog_step axis=X distance=10`.
//
// Each action is a small struct with a name, a one-line help and a Fields() visitor that lists
// its parameters; the parser, the JSON log and docs/gui.md's table are built from it.
#pragma once

#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibration/base/expected.h"

namespace anthesis::gui {

// Whether a parameter must be given.
enum class Need { kRequired, kOptional };

namespace actions {

struct Quit {
  static constexpr const char* kName = "quit";
  static constexpr const char* kHelp = "close the station (settings are saved)";
  template <class F> void Fields(F&&) {}
};

struct ShowPanel {
  static constexpr const char* kName = "show_panel";
  static constexpr const char* kHelp = "show or hide a panel";
  std::string panel;
  bool visible = true;
  template <class F> void Fields(F&& f) {
    f("panel", panel, Need::kRequired, "panel id: camera, scene, machine, calibration, log, settings");
    f("visible", visible, Need::kOptional, "true shows it, false hides it");
  }
};

struct FocusPanel {
  static constexpr const char* kName = "focus_panel";
  static constexpr const char* kHelp = "bring a panel's tab to the front of its area";
  std::string panel;
  template <class F> void Fields(F&& f) { f("panel", panel, Need::kRequired, "panel id"); }
};

struct MovePanel {
  static constexpr const char* kName = "move_panel";
  static constexpr const char* kHelp = "move a panel to another dock area";
  std::string panel;
  std::string area;
  template <class F> void Fields(F&& f) {
    f("panel", panel, Need::kRequired, "panel id");
    f("area", area, Need::kRequired, "left, right, bottom_left or bottom_right");
  }
};

struct ResetLayout {
  static constexpr const char* kName = "reset_layout";
  static constexpr const char* kHelp = "restore the default panel layout";
  template <class F> void Fields(F&&) {}
};

struct SetLayout {
  static constexpr const char* kName = "set_layout";
  static constexpr const char* kHelp = "move the splitters (fractions of the window)";
  double left_fraction = -1.0;
  double top_fraction = -1.0;
  template <class F> void Fields(F&& f) {
    f("left", left_fraction, Need::kOptional, "width of the left column, 0.2..0.8");
    f("top", top_fraction, Need::kOptional, "height of the upper row, 0.2..0.9");
  }
};

struct SetSetting {
  static constexpr const char* kName = "set";
  static constexpr const char* kHelp = "change a setting (see the settings table)";
  std::string key;
  std::string value;
  template <class F> void Fields(F&& f) {
    f("key", key, Need::kRequired, "setting key, e.g. camera.show_mask");
    f("value", value, Need::kRequired, "new value");
  }
};

struct SaveSettings {
  static constexpr const char* kName = "save_settings";
  static constexpr const char* kHelp = "write settings and layout to the config folder now";
  template <class F> void Fields(F&&) {}
};

struct SetViewPreset {
  static constexpr const char* kName = "view_preset";
  static constexpr const char* kHelp = "put the 3D view's camera at a preset";
  std::string preset;
  template <class F> void Fields(F&& f) {
    f("preset", preset, Need::kRequired,
      "iso, top, front, side, camera (through the rig camera) or flowers (the located flowers)");
  }
};

struct OrbitView {
  static constexpr const char* kName = "orbit_view";
  static constexpr const char* kHelp = "turn and zoom the 3D view, as a mouse drag and wheel do";
  double azimuth_deg = 0.0;
  double elevation_deg = 0.0;
  double zoom = 1.0;
  template <class F> void Fields(F&& f) {
    f("azimuth", azimuth_deg, Need::kOptional, "degrees about the view's up axis");
    f("elevation", elevation_deg, Need::kOptional, "degrees up or down");
    f("zoom", zoom, Need::kOptional, "factor > 1 moves closer");
  }
};

struct SelectFlower {
  static constexpr const char* kName = "select_flower";
  static constexpr const char* kHelp = "select a flower by id in every panel (-1 clears)";
  int id = -1;
  template <class F> void Fields(F&& f) { f("id", id, Need::kRequired, "flower id, -1 for none"); }
};

struct SelectLocatedFlower {
  static constexpr const char* kName = "select_located_flower";
  static constexpr const char* kHelp = "select the k-th located flower of the last view pair (0 = the first), as picking it in the list does";
  int index = 0;
  template <class F> void Fields(F&& f) { f("index", index, Need::kOptional, "0-based place among the located flowers"); }
};

struct SelectFlowerAt {
  static constexpr const char* kName = "select_flower_at";
  static constexpr const char* kHelp = "select the flower under an image pixel, as a click does";
  double u = 0.0;
  double v = 0.0;
  template <class F> void Fields(F&& f) {
    f("u", u, Need::kRequired, "image column in pixels");
    f("v", v, Need::kRequired, "image row in pixels");
  }
};

struct CancelTask {
  static constexpr const char* kName = "cancel_task";
  static constexpr const char* kHelp = "ask a background task to stop";
  int task_id = -1;
  template <class F> void Fields(F&& f) {
    f("id", task_id, Need::kOptional, "task id from the state dump; -1 = every task");
  }
};

struct DismissToasts {
  static constexpr const char* kName = "dismiss_toasts";
  static constexpr const char* kHelp = "close every notification";
  template <class F> void Fields(F&&) {}
};

struct RunFrameBenchmark {
  static constexpr const char* kName = "bench_frames";
  static constexpr const char* kHelp = "time the next N frames (p50/p95 go to the state dump)";
  int frames = 120;
  template <class F> void Fields(F&& f) { f("frames", frames, Need::kRequired, "frames to time"); }
};

struct LoadRig {
  static constexpr const char* kName = "load_rig";
  static constexpr const char* kHelp = "load a rig profile (disconnects the machine first)";
  std::string profile;
  template <class F> void Fields(F&& f) {
    f("profile", profile, Need::kRequired, "pollinator, harvester, or a path to a rig YAML");
  }
};

struct OpenCamera {
  static constexpr const char* kName = "camera_open";
  static constexpr const char* kHelp = "open a camera source for the Camera panel";
  std::string source;
  template <class F> void Fields(F&& f) {
    f("source", source, Need::kRequired, "sim[:CAMERA], board[:CAMERA] (a simulated chessboard), stereoboard[:LEFT,RIGHT] (the stereo pair and a held board, side by side), v4l2:/dev/videoN, video:PATH or folder:PATH");
  }
};

struct CloseCamera {
  static constexpr const char* kName = "camera_close";
  static constexpr const char* kHelp = "stop the camera";
  template <class F> void Fields(F&&) {}
};

struct PauseCamera {
  static constexpr const char* kName = "camera_pause";
  static constexpr const char* kHelp = "freeze (or resume) the live frame";
  bool paused = true;
  template <class F> void Fields(F&& f) { f("paused", paused, Need::kOptional, "true freezes, false resumes"); }
};

struct StepCamera {
  static constexpr const char* kName = "camera_step";
  static constexpr const char* kHelp = "while frozen, take exactly one more frame";
  template <class F> void Fields(F&&) {}
};

// The machine. `controller` names a controller of the rig profile ("gantry", "arm"); "all"
// where it says so.
struct ConnectMachine {
  static constexpr const char* kName = "connect";
  static constexpr const char* kHelp = "open a controller's serial port and talk GRBL to it";
  std::string controller = "gantry";
  std::string port;
  template <class F> void Fields(F&& f) {
    f("controller", controller, Need::kOptional, "controller name (default gantry)");
    f("port", port, Need::kOptional, "serial device; default: the emulator's pty, else the profile's port");
  }
};

struct DisconnectMachine {
  static constexpr const char* kName = "disconnect";
  static constexpr const char* kHelp = "close a controller's port";
  std::string controller = "all";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name or all"); }
};

struct HomeMachine {
  static constexpr const char* kName = "home";
  static constexpr const char* kHelp = "run the homing cycle ($H)";
  std::string controller = "gantry";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name"); }
};

struct UnlockMachine {
  static constexpr const char* kName = "unlock";
  static constexpr const char* kHelp = "clear an alarm lock ($X); the position must be re-established";
  std::string controller = "gantry";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name"); }
};

struct FeedHold {
  static constexpr const char* kName = "feed_hold";
  static constexpr const char* kHelp = "decelerate to a controlled stop (!); resume continues";
  std::string controller = "all";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name or all"); }
};

struct ResumeMachine {
  static constexpr const char* kName = "resume";
  static constexpr const char* kHelp = "resume after a feed hold or STOP (~)";
  std::string controller = "all";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name or all"); }
};

struct SoftReset {
  static constexpr const char* kName = "soft_reset";
  static constexpr const char* kHelp = "reset the controller (0x18): stops everything, drops queued lines";
  std::string controller = "all";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name or all"); }
};

struct JogStep {
  static constexpr const char* kName = "jog_step";
  static constexpr const char* kHelp = "jog one axis by a distance (clamped to the soft limits)";
  std::string axis;
  double distance = 0.0;
  std::string controller = "gantry";
  double feed = 0.0;
  template <class F> void Fields(F&& f) {
    f("axis", axis, Need::kRequired, "axis letter, e.g. X");
    f("distance", distance, Need::kRequired, "signed distance in the axis' units (mm or deg)");
    f("controller", controller, Need::kOptional, "controller name (default gantry)");
    f("feed", feed, Need::kOptional, "units/min; 0 = the jog setting");
  }
};

struct JogStart {
  static constexpr const char* kName = "jog_start";
  static constexpr const char* kHelp = "start a continuous jog; it stops on jog_stop, focus loss or a stalled UI";
  std::string axis;
  double direction = 1.0;
  std::string controller = "gantry";
  double feed = 0.0;
  template <class F> void Fields(F&& f) {
    f("axis", axis, Need::kRequired, "axis letter");
    f("direction", direction, Need::kOptional, "+1 or -1");
    f("controller", controller, Need::kOptional, "controller name (default gantry)");
    f("feed", feed, Need::kOptional, "units/min; 0 = the jog setting");
  }
};

struct JogStop {
  static constexpr const char* kName = "jog_stop";
  static constexpr const char* kHelp = "stop continuous jogging (the key or button was released)";
  std::string controller = "all";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name or all"); }
};

struct StopAll {
  static constexpr const char* kName = "stop";
  static constexpr const char* kHelp = "STOP: hold every controller at once and stop every jog and program";
  template <class F> void Fields(F&&) {}
};

struct SendLine {
  static constexpr const char* kName = "send";
  static constexpr const char* kHelp = "send one G-code or $ line (checked against the soft limits)";
  std::string line;
  std::string controller = "gantry";
  template <class F> void Fields(F&& f) {
    f("line", line, Need::kRequired, "the line, e.g. \"G0 X-100\"");
    f("controller", controller, Need::kOptional, "controller name (default gantry)");
  }
};

struct TrustPosition {
  static constexpr const char* kName = "trust_position";
  static constexpr const char* kHelp = "vouch for the machine position without homing";
  std::string controller = "gantry";
  template <class F> void Fields(F&& f) { f("controller", controller, Need::kOptional, "controller name"); }
};

struct EndEffector {
  static constexpr const char* kName = "end_effector";
  static constexpr const char* kHelp = "run one of the end-effector's actions or sequences from the rig profile";
  std::string name;
  template <class F> void Fields(F&& f) {
    f("name", name, Need::kRequired, "an action (spray_pulse, claws_close...) or sequence (grip...)");
  }
};

struct WindowFocus {
  static constexpr const char* kName = "window_focus";
  static constexpr const char* kHelp = "the window gained or lost the keyboard focus (losing it stops jogs)";
  bool focused = false;
  template <class F> void Fields(F&& f) { f("focused", focused, Need::kRequired, "true or false"); }
};

struct CapturePair {
  static constexpr const char* kName = "capture_pair";
  static constexpr const char* kHelp = "take a view pair (binocular, or a gantry move of one camera) and locate the flowers in 3D";
  double baseline_mm = 0.0;
  template <class F> void Fields(F&& f) {
    f("baseline_mm", baseline_mm, Need::kOptional,
      "one-camera rigs: gantry move between the views; 0 = the rig profile's two_view_baseline_mm");
  }
};

struct PlanGoto {
  static constexpr const char* kName = "plan_goto";
  static constexpr const char* kHelp = "plan the gantry + arm move to a located flower's approach start and show it (nothing moves)";
  int id = -1;
  template <class F> void Fields(F&& f) { f("id", id, Need::kRequired, "flower id (-1: the selected flower)"); }
};

struct GoToFlower {
  static constexpr const char* kName = "goto_flower";
  static constexpr const char* kHelp = "move the gantry (when needed) and then the arm to a located flower's approach start (needs confirmed=true, as the dialog's OK)";
  int id = -1;
  bool confirmed = false;
  template <class F> void Fields(F&& f) {
    f("id", id, Need::kRequired, "flower id (-1: the selected flower)");
    f("confirmed", confirmed, Need::kOptional, "the operator confirmed the move");
  }
};

struct CalibStart {
  static constexpr const char* kName = "calib_start";
  static constexpr const char* kHelp = "start a calibration session on the Camera panel's frames (board and model from the settings unless given)";
  std::string board;
  double square_mm = 0.0;
  std::string model;
  bool stereo = false;
  template <class F> void Fields(F&& f) {
    f("board", board, Need::kOptional, "inner corners COLSxROWS, e.g. 9x6 (default: calibration.board)");
    f("square_mm", square_mm, Need::kOptional, "square side in mm (default: calibration.square_mm)");
    f("model", model, Need::kOptional, "pinhole5, pinhole8 or fisheye (default: calibration.model)");
    f("stereo", stereo, Need::kOptional, "a stereo pair: side-by-side frames (left | right), e.g. the stereoboard source");
  }
};

struct CalibStop {
  static constexpr const char* kName = "calib_stop";
  static constexpr const char* kHelp = "end the calibration session (its views are dropped)";
  template <class F> void Fields(F&&) {}
};

struct CalibCapture {
  static constexpr const char* kName = "calib_capture";
  static constexpr const char* kHelp = "add the last frame whose board was found as a view";
  template <class F> void Fields(F&&) {}
};

struct CalibAutoCapture {
  static constexpr const char* kName = "calib_auto";
  static constexpr const char* kHelp = "capture automatically when a new board pose is held still";
  bool enabled = true;
  template <class F> void Fields(F&& f) { f("enabled", enabled, Need::kRequired, "true or false"); }
};

struct CalibRemoveView {
  static constexpr const char* kName = "calib_remove_view";
  static constexpr const char* kHelp = "remove a captured view by id";
  int id = 0;
  template <class F> void Fields(F&& f) { f("id", id, Need::kRequired, "view id as listed"); }
};

struct CalibClearViews {
  static constexpr const char* kName = "calib_clear";
  static constexpr const char* kHelp = "remove every captured view";
  template <class F> void Fields(F&&) {}
};

struct CalibSolve {
  static constexpr const char* kName = "calib_solve";
  static constexpr const char* kHelp = "solve the calibration and its report on a worker (cross-validation, view effects, uncertainty map)";
  template <class F> void Fields(F&&) {}
};

struct CalibCancel {
  static constexpr const char* kName = "calib_cancel";
  static constexpr const char* kHelp = "cancel a running calibration solve";
  template <class F> void Fields(F&&) {}
};

struct CalibSave {
  static constexpr const char* kName = "calib_save";
  static constexpr const char* kHelp = "save the solved camera as OpenCV or ROS YAML";
  std::string path;
  std::string format = "opencv";
  template <class F> void Fields(F&& f) {
    f("path", path, Need::kRequired, "file to write (.yaml)");
    f("format", format, Need::kOptional, "opencv (camera_matrix, distortion_coefficients) or ros (camera_info)");
  }
};

struct CalibRigRun {
  static constexpr const char* kName = "calib_rig_run";
  static constexpr const char* kHelp = "camera to rig: drive the gantry through capture poses around where it is, take the board at each, solve camera-to-gantry on a worker";
  double step_mm = 40.0;
  double feed = 1500.0;
  template <class F> void Fields(F&& f) {
    f("step_mm", step_mm, Need::kOptional, "move of each axis between the poses (5..200 mm)");
    f("feed", feed, Need::kOptional, "feed of the capture moves, mm/min");
  }
};

struct CalibRigCancel {
  static constexpr const char* kName = "calib_rig_cancel";
  static constexpr const char* kHelp = "stop the camera-to-rig step (no further moves; the move under way ends at its checked target)";
  template <class F> void Fields(F&&) {}
};

struct CalibRigSave {
  static constexpr const char* kName = "calib_rig_save";
  static constexpr const char* kHelp = "save the camera-to-rig result: JSON (the fields of `anthesis calib gantry --json`), or .yaml: the camera's entry for the rig profile with its solved mounting";
  std::string path;
  template <class F> void Fields(F&& f) { f("path", path, Need::kRequired, "file to write (.json, or .yaml for the rig profile's camera entry)"); }
};

struct CalibRigTouchOff {
  static constexpr const char* kName = "calib_rig_touch_off";
  static constexpr const char* kHelp = "camera to rig: record the board origin where the tool tip touches the board's origin corner (machine position + the profile's tool offset)";
  double std_mm = 0.5;
  template <class F> void Fields(F&& f) {
    f("std_mm", std_mm, Need::kOptional, "how well the tip was put on the corner (mm, one std dev per axis)");
  }
};

struct CalibRigOrigin {
  static constexpr const char* kName = "calib_rig_origin";
  static constexpr const char* kHelp = "camera to rig: type the board origin (its first inner corner) in gantry coordinates; a board on the carriage: in carriage coordinates";
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  double std_mm = 0.5;
  template <class F> void Fields(F&& f) {
    f("x", x, Need::kRequired, "mm");
    f("y", y, Need::kRequired, "mm");
    f("z", z, Need::kRequired, "mm");
    f("std_mm", std_mm, Need::kOptional, "its uncertainty (mm, one std dev per axis)");
  }
};

struct CalibHandEyeRun {
  static constexpr const char* kName = "calib_handeye_run";
  static constexpr const char* kHelp = "hand-eye: from the start pose (board on the flange in view) plan capture poses that keep it in view inside the limits, drive the arm through them, take the board at each, solve on a worker";
  int views = 8;
  double angle_deg = 15.0;
  double feed = 1800.0;
  template <class F> void Fields(F&& f) {
    f("views", views, Need::kOptional, "poses, the start included (4..20)");
    f("angle_deg", angle_deg, Need::kOptional, "turn of the flange about the board's centre between poses (3..40)");
    f("feed", feed, Need::kOptional, "joint feed of the capture moves, deg/min");
  }
};

struct CalibHandEyeCancel {
  static constexpr const char* kName = "calib_handeye_cancel";
  static constexpr const char* kHelp = "stop the hand-eye step (no further moves)";
  template <class F> void Fields(F&&) {}
};

struct CalibHandEyeSave {
  static constexpr const char* kName = "calib_handeye_save";
  static constexpr const char* kHelp = "save the hand-eye result as JSON (the fields of `anthesis calib handeye --json`)";
  std::string path;
  template <class F> void Fields(F&& f) { f("path", path, Need::kRequired, "file to write (.json)"); }
};

}  // namespace actions

using Action = std::variant<actions::Quit,
                            actions::ShowPanel,
                            actions::FocusPanel,
                            actions::MovePanel,
                            actions::ResetLayout,
                            actions::SetLayout,
                            actions::SetSetting,
                            actions::SaveSettings,
                            actions::SetViewPreset,
                            actions::OrbitView,
                            actions::SelectFlower,
                            actions::SelectFlowerAt,
                            actions::SelectLocatedFlower,
                            actions::CancelTask,
                            actions::DismissToasts,
                            actions::RunFrameBenchmark,
                            actions::LoadRig,
                            actions::OpenCamera,
                            actions::CloseCamera,
                            actions::PauseCamera,
                            actions::StepCamera,
                            actions::ConnectMachine,
                            actions::DisconnectMachine,
                            actions::HomeMachine,
                            actions::UnlockMachine,
                            actions::FeedHold,
                            actions::ResumeMachine,
                            actions::SoftReset,
                            actions::JogStep,
                            actions::JogStart,
                            actions::JogStop,
                            actions::StopAll,
                            actions::SendLine,
                            actions::TrustPosition,
                            actions::EndEffector,
                            actions::WindowFocus,
                            actions::CapturePair,
                            actions::PlanGoto,
                            actions::GoToFlower,
                            actions::CalibStart,
                            actions::CalibStop,
                            actions::CalibCapture,
                            actions::CalibAutoCapture,
                            actions::CalibRemoveView,
                            actions::CalibClearViews,
                            actions::CalibSolve,
                            actions::CalibCancel,
                            actions::CalibSave,
                            actions::CalibRigRun,
                            actions::CalibRigCancel,
                            actions::CalibRigSave,
                            actions::CalibRigTouchOff,
                            actions::CalibRigOrigin,
                            actions::CalibHandEyeRun,
                            actions::CalibHandEyeCancel,
                            actions::CalibHandEyeSave>;

// An action's script name ("jog_step").
std::string ActionName(const Action& action);
// {"action": name, param: value...} for logs and state dumps.
nlohmann::json ActionToJson(const Action& action);

// One parameter of one action, for documentation and error messages.
struct ActionParamInfo {
  std::string name;
  std::string type;  // "text", "bool", "number", "integer"
  bool required = false;
  std::string help;
};
struct ActionInfo {
  std::string name;
  std::string help;
  std::vector<ActionParamInfo> params;
};
// Every action, in declaration order.
std::vector<ActionInfo> ActionCatalogue();

// Arguments as a script line gives them: positional values fill the parameters in order, then
// key=value pairs name them.
struct ActionArgs {
  std::vector<std::string> positional;
  std::vector<std::pair<std::string, std::string>> named;
};
// Builds an action from its name and arguments; errors say which argument was wrong and why
// (unknown action with the nearest name, missing, unknown or badly typed parameter).
Expected<Action> MakeAction(const std::string& name, const ActionArgs& args);

// The catalogue's name closest to `name` (edit distance), for "did you mean" hints.
std::string NearestName(const std::string& name, const std::vector<std::string>& names);

}  // namespace anthesis::gui
