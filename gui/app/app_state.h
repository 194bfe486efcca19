// AppState: everything the panels show, owned by the UI thread. The Controller changes it
// (from actions and from the results workers send back); panels only read it. The off-screen
// mode dumps it as JSON after every script step, and scripts wait on paths into that dump.
#pragma once

#include <cstdint>
#include <deque>
#include <array>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibration/base/expected.h"
#include "gui/app/calibration_view.h"
#include "gui/app/camera_service.h"
#include "gui/app/hand_eye_view.h"
#include "gui/app/pair_locator.h"
#include "gui/app/rig_calibration_view.h"
#include "gui/app/rig_state.h"
#include "gui/app/scene_content.h"
#include "gui/app/settings.h"

namespace anthesis::gui {

// The four areas of the fixed dock layout; each shows its panels as tabs.
enum class DockArea { kLeft, kRight, kBottomLeft, kBottomRight };
inline constexpr DockArea kAllDockAreas[] = {DockArea::kLeft, DockArea::kRight,
                                             DockArea::kBottomLeft, DockArea::kBottomRight};
const char* DockAreaName(DockArea area);  // "left", "right", "bottom_left", "bottom_right"
Expected<DockArea> ParseDockArea(const std::string& name);

struct PanelState {
  bool visible = true;
  DockArea area = DockArea::kLeft;
};

struct LayoutState {
  double left_fraction = 0.52;  // width of the left column, of the window's width
  double top_fraction = 0.58;   // height of the upper row, of the space between bars
  std::map<DockArea, std::string> front_panel;  // the tab shown in each area
};

enum class Severity { kInfo, kWarning, kError };
const char* SeverityName(Severity severity);

// One message for the operator: shown as a toast for a few seconds, kept in the log.
struct Notice {
  uint64_t id = 0;
  Severity severity = Severity::kInfo;
  std::string text;
  double time_s = 0.0;  // station clock when it was raised
};

enum class TaskStatus { kRunning, kDone, kFailed, kCancelled };
const char* TaskStatusName(TaskStatus status);

// A background task as the progress bars show it.
struct TaskView {
  int id = 0;
  std::string name;
  double fraction = 0.0;  // [0, 1]
  std::string stage;
  bool cancellable = true;
  TaskStatus status = TaskStatus::kRunning;
  std::string error;  // for kFailed
  double elapsed_s = 0.0;
  double finished_at_s = 0.0;  // station clock; finished tasks fade out of the bars
};

// How fast the UI draws (a rolling window of recent frames).
struct FrameStats {
  uint64_t frame_count = 0;
  double fps = 0.0;
  double last_ms = 0.0;  // the previous frame, from the start of one to the start of the next
  double p50_ms = 0.0;
  double p95_ms = 0.0;
};

// Where one UI frame's time went (milliseconds).
struct FrameTiming {
  double frame_ms = 0.0;   // the whole loop iteration
  double update_ms = 0.0;  // events, controller update, actions
  double build_ms = 0.0;   // ImGui widgets (CPU), without the 3D view's render
  double scene_ms = 0.0;   // VTK render of the 3D view (only when it changed)
  double draw_ms = 0.0;    // ImGui's draw data through OpenGL, finished (llvmpipe: the rasteriser)
  double swap_ms = 0.0;    // buffer swap (under Xvfb: the copy to the X server)
  double cpu_ms = 0.0;     // CPU time the UI thread used in the frame (wall - cpu = waiting for a core)
  int vertices = 0;        // ImGui vertices drawn
  int draw_commands = 0;   // ImGui draw commands (one per texture / clip change)
};

// p50 / p95 / max of one stage over a benchmark.
struct StageQuantiles {
  double p50_ms = 0.0;
  double p95_ms = 0.0;
  double max_ms = 0.0;
};

// A frame-time measurement over N frames (the bench_frames action, `--frames N`).
struct FrameBenchmark {
  bool running = false;
  int frames_wanted = 0;
  std::vector<FrameTiming> timings;
  double start_clock_s = 0.0;
  int64_t camera_frames_at_start = 0;
  std::string load_at_start;  // /proc/loadavg's three load averages, as the run began and ended
  // Results once done.
  int frames = 0;
  double p50_ms = 0.0;
  double p95_ms = 0.0;
  double max_ms = 0.0;
  double mean_fps = 0.0;
  double scene_p50_ms = 0.0;
  double ui_p50_ms = 0.0;  // build + draw
  std::map<std::string, StageQuantiles> stages;  // update, build, scene, draw, swap
  double camera_fps = 0.0;  // frames the camera delivered per second during the run
  int vertices_p50 = 0;
  int draw_commands_p50 = 0;
  std::string load_at_end;
};

// Requests for the 3D view's camera; the scene panel applies each new revision once.
struct SceneViewRequest {
  uint64_t revision = 0;
  std::string preset = "iso";  // the last preset asked for
  double azimuth_deg = 0.0;    // the last orbit asked for (applied after the preset)
  double elevation_deg = 0.0;
  double zoom = 1.0;
  bool is_orbit = false;  // the last request was an orbit, not a preset
};

// The Controller's verdict on one posted action (scripts wait for theirs).
struct ActionRecord {
  uint64_t sequence = 0;
  std::string name;
  bool ok = true;
  std::string error;
  double time_s = 0.0;
};

// The planned (and then executed) move to a flower's approach start: the gantry first when the
// flower is out of the arm's reach from where the carriage stands, then the arm.
struct GotoPlanView {
  int flower_id = -1;
  bool ok = false;
  std::string reason;  // why there is no plan
  std::map<char, double> gantry_from;  // machine position now
  std::map<char, double> gantry_to;    // the position the plan needs (== from: no gantry move)
  bool gantry_moves = false;
  std::array<double, 6> arm_joints_deg{};  // DH joints at the approach start
  std::string arm_line;                    // the arm controller's move
  std::vector<Eigen::Vector3d> path;       // tool tip: now, after the gantry move, approach start ... standoff
  double min_clearance_mm = 0.0;           // the approach's clearance to other flowers
  double arm_sweep_clearance_mm = 0.0;     // arm to the flowers while the gantry moves
  double plan_ms = 0.0;
  std::string phase = "idle";  // idle, planned, gantry, arm, done, failed
  std::string error;
  nlohmann::json ToJson() const;
};

struct Selection {
  int flower_id = -1;  // -1: none
};

// The Camera panel's source and latest processed frame.
struct CameraView {
  std::string source;  // as opened: "sim", "v4l2:/dev/video0", "video:PATH", "folder:PATH"
  CameraStats stats;
  std::shared_ptr<const CameraSnapshot> latest;  // null until the first frame
  nlohmann::json ToJson() const;
};

// The last view pair: its depth view and the flowers located in 3D.
struct PairView {
  std::string phase = "idle";  // idle, first_view, moving, second_view, computing, done, failed
  double fraction = 0.0;
  std::string error;
  bool binocular = false;
  uint64_t revision = 0;  // increases with every new result
  cv::Mat depth_bgr;      // colour disparity of the rectified first view
  std::vector<LocatedFlower> flowers;
  double baseline_mm = 0.0;
  double density = 0.0;
  int max_disparity_px = 0;
  double disparity_ms = 0.0;
  double locate_ms = 0.0;
  double total_ms = 0.0;
  size_t cloud_points = 0;
  nlohmann::json ToJson() const;
};

struct AppState {
  double clock_s = 0.0;  // seconds since the station started
  Settings settings;
  std::map<std::string, PanelState> panels;  // by panel id
  LayoutState layout;
  std::string config_dir;  // where settings persist; empty = not persisted (off-screen default)

  RigState rig;        // the machine: profile, controllers, positions
  SceneContent scene;  // what the 3D view shows
  CameraView camera;   // live frames and detections
  PairView pair;       // the last view pair's depth and 3D flowers
  GotoPlanView goto_plan;  // the move to the selected flower
  CalibrationView calibration;  // the calibration wizard
  RigCalibrationView calibration_rig;  // its camera-to-rig step
  HandEyeView calibration_handeye;     // its hand-eye step

  FrameStats frame;
  FrameBenchmark benchmark;
  SceneViewRequest scene_view;
  Selection selection;

  std::vector<TaskView> tasks;           // running and recently finished (the progress bars)
  std::deque<TaskView> finished_tasks;   // the last finished ones, newest last (bounded)
  std::deque<Notice> log;       // everything raised, newest last (bounded)
  std::vector<Notice> toasts;   // the ones still on screen
  uint64_t next_notice_id = 1;

  std::deque<ActionRecord> action_log;  // the latest verdicts, newest last (bounded)

  bool window_focused = true;  // losing the focus stops every jog (the dead-man)
  bool quit_requested = false;
  bool save_requested = false;  // the station writes the settings file at the end of the frame

  // Raises a message: into the log, and as a toast for warnings and errors (and info when
  // asked), so errors are always visible.
  void Notify(Severity severity, std::string text, bool toast = true);

  nlohmann::json ToJson() const;
};

}  // namespace anthesis::gui
