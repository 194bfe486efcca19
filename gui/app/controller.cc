#include "gui/app/controller.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "calibration/base/timing.h"
#include "gui/app/frame_sources.h"
#include "gui/app/rig_geometry.h"

#include <opencv2/imgproc.hpp>

namespace anthesis::gui {

namespace {
constexpr size_t kMaxActionRecords = 200;
constexpr double kToastSeconds = 6.0;        // info and warnings
constexpr double kErrorToastSeconds = 12.0;  // errors stay longer
constexpr size_t kFrameWindow = 120;         // frames in the status bar's rolling fps
}  // namespace

void ResetLayoutState(AppState& state, const std::vector<PanelInfo>& panels) {
  state.panels.clear();
  state.layout = LayoutState{};
  for (const auto& panel : panels) {
    state.panels[panel.id] = PanelState{panel.default_visible, panel.default_area};
    if (panel.default_visible && state.layout.front_panel.count(panel.default_area) == 0) {
      state.layout.front_panel[panel.default_area] = panel.id;
    }
  }
}

Controller::Controller(AppState& state, std::vector<PanelInfo> panels, Services& services)
    : state_(state), panels_(std::move(panels)), services_(services), tasks_(services.tasks) {
  if (state_.panels.empty()) ResetLayoutState(state_, panels_);
}

void Controller::Process(std::vector<QueuedAction> queued) {
  for (auto& item : queued) (void)Apply(item.action, item.sequence);
}

Status Controller::Apply(const Action& action, uint64_t sequence) {
  Status status = std::visit([this](const auto& a) { return Handle(a); }, action);
  ActionRecord record{sequence, ActionName(action), status.ok(),
                      status.ok() ? "" : status.error().message, state_.clock_s};
  if (!status.ok()) {
    state_.Notify(Severity::kError, record.name + ": " + record.error);
  }
  state_.action_log.push_back(std::move(record));
  while (state_.action_log.size() > kMaxActionRecords) state_.action_log.pop_front();
  return status;
}

void Controller::Update() {
  tasks_.Pump(state_);
  UpdateCamera();
  UpdateMachine();
  UpdatePair();
  UpdateReach();
  UpdateCalibration();
  UpdateRigCalibration();
  UpdateHandEye();
  UpdateGoto();
  std::erase_if(state_.toasts, [&](const Notice& n) {
    const double life = n.severity == Severity::kError ? kErrorToastSeconds : kToastSeconds;
    return state_.clock_s - n.time_s > life;
  });
}

void Controller::RecordFrame(double frame_ms, double scene_ms, double ui_ms) {
  FrameTiming timing;
  timing.frame_ms = frame_ms;
  timing.scene_ms = scene_ms;
  timing.build_ms = ui_ms;
  RecordFrame(timing);
}

namespace {

// The machine's load averages ("1.20 0.95 0.80"), for the benchmark's record.
std::string LoadAverages() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  if (!(in >> one >> five >> fifteen)) return "unknown";
  return one + " " + five + " " + fifteen;
}

StageQuantiles QuantilesOf(const std::vector<FrameTiming>& timings, double FrameTiming::*stage) {
  std::vector<double> values;
  values.reserve(timings.size());
  for (const auto& t : timings) values.push_back(t.*stage);
  return {Quantile(values, 0.5), Quantile(values, 0.95), *std::max_element(values.begin(), values.end())};
}

}  // namespace

void Controller::RecordFrame(const FrameTiming& timing) {
  const double frame_ms = timing.frame_ms;
  state_.frame.frame_count++;
  state_.frame.last_ms = frame_ms;
  recent_frame_ms_.push_back(frame_ms);
  if (recent_frame_ms_.size() > kFrameWindow) {
    recent_frame_ms_.erase(recent_frame_ms_.begin(),
                           recent_frame_ms_.begin() + static_cast<long>(recent_frame_ms_.size() - kFrameWindow));
  }
  const double mean = Mean(recent_frame_ms_);
  state_.frame.fps = mean > 0.0 ? 1000.0 / mean : 0.0;
  state_.frame.p50_ms = Quantile(recent_frame_ms_, 0.5);
  state_.frame.p95_ms = Quantile(recent_frame_ms_, 0.95);

  FrameBenchmark& bench = state_.benchmark;
  if (!bench.running) return;
  bench.timings.push_back(timing);
  if (static_cast<int>(bench.timings.size()) < bench.frames_wanted) return;
  bench.running = false;
  bench.frames = static_cast<int>(bench.timings.size());
  const StageQuantiles whole = QuantilesOf(bench.timings, &FrameTiming::frame_ms);
  bench.p50_ms = whole.p50_ms;
  bench.p95_ms = whole.p95_ms;
  bench.max_ms = whole.max_ms;
  double total_ms = 0.0;
  std::vector<double> ui;
  for (const auto& t : bench.timings) {
    total_ms += t.frame_ms;
    ui.push_back(t.build_ms + t.draw_ms);
  }
  bench.mean_fps = total_ms > 0.0 ? 1000.0 * bench.frames / total_ms : 0.0;
  bench.ui_p50_ms = Quantile(ui, 0.5);
  std::vector<double> vertices, commands;
  for (const auto& t : bench.timings) {
    vertices.push_back(t.vertices);
    commands.push_back(t.draw_commands);
  }
  bench.vertices_p50 = static_cast<int>(Quantile(vertices, 0.5));
  bench.draw_commands_p50 = static_cast<int>(Quantile(commands, 0.5));
  bench.stages = {{"update", QuantilesOf(bench.timings, &FrameTiming::update_ms)},
                  {"build", QuantilesOf(bench.timings, &FrameTiming::build_ms)},
                  {"scene", QuantilesOf(bench.timings, &FrameTiming::scene_ms)},
                  {"draw", QuantilesOf(bench.timings, &FrameTiming::draw_ms)},
                  {"swap", QuantilesOf(bench.timings, &FrameTiming::swap_ms)},
                  {"cpu", QuantilesOf(bench.timings, &FrameTiming::cpu_ms)}};
  bench.scene_p50_ms = bench.stages["scene"].p50_ms;
  const double elapsed_s = state_.clock_s - bench.start_clock_s;
  const int64_t camera_frames = state_.camera.stats.frames_captured - bench.camera_frames_at_start;
  bench.camera_fps = elapsed_s > 0.0 ? static_cast<double>(camera_frames) / elapsed_s : 0.0;
  bench.load_at_end = LoadAverages();
  char text[200];
  std::snprintf(text, sizeof(text), "frame time over %d frames: p50 %.2f ms, p95 %.2f ms (%.1f fps), load %s",
                bench.frames, bench.p50_ms, bench.p95_ms, bench.mean_fps, bench.load_at_end.c_str());
  state_.Notify(Severity::kInfo, text, false);
}

Status Controller::RequirePanel(const std::string& id) const {
  if (state_.panels.count(id) > 0) return Status::Ok();
  std::string known;
  for (const auto& p : panels_) known += (known.empty() ? "" : ", ") + p.id;
  return MakeError(ErrorCode::kNotFound, "no panel '" + id + "' (panels: " + known + ")");
}

Status Controller::Handle(const actions::Quit&) {
  state_.quit_requested = true;
  return Status::Ok();
}

Status Controller::Handle(const actions::ShowPanel& a) {
  ANTHESIS_RETURN_IF_ERROR(RequirePanel(a.panel));
  PanelState& panel = state_.panels[a.panel];
  panel.visible = a.visible;
  auto& front = state_.layout.front_panel[panel.area];
  if (a.visible) {
    front = a.panel;  // showing a panel brings it to the front of its area
  } else if (front == a.panel) {
    front.clear();
    for (const auto& p : panels_) {
      const PanelState& other = state_.panels[p.id];
      if (other.visible && other.area == panel.area) {
        front = p.id;
        break;
      }
    }
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::FocusPanel& a) {
  ANTHESIS_RETURN_IF_ERROR(RequirePanel(a.panel));
  PanelState& panel = state_.panels[a.panel];
  panel.visible = true;
  state_.layout.front_panel[panel.area] = a.panel;
  return Status::Ok();
}

Status Controller::Handle(const actions::MovePanel& a) {
  ANTHESIS_RETURN_IF_ERROR(RequirePanel(a.panel));
  auto area = ParseDockArea(a.area);
  if (!area.ok()) return area.error();
  PanelState& panel = state_.panels[a.panel];
  const DockArea old_area = panel.area;
  panel.area = *area;
  panel.visible = true;
  if (state_.layout.front_panel[old_area] == a.panel) state_.layout.front_panel[old_area].clear();
  state_.layout.front_panel[*area] = a.panel;
  return Status::Ok();
}

Status Controller::Handle(const actions::ResetLayout&) {
  const Settings settings = state_.settings;
  ResetLayoutState(state_, panels_);
  state_.settings = settings;
  return Status::Ok();
}

Status Controller::Handle(const actions::SetLayout& a) {
  // -1 (the default) leaves a splitter where it is.
  if (a.left_fraction != -1.0 && !(a.left_fraction >= 0.2 && a.left_fraction <= 0.8)) {
    return MakeError(ErrorCode::kInvalidArgument, "left must be within [0.2, 0.8]");
  }
  if (a.top_fraction != -1.0 && !(a.top_fraction >= 0.2 && a.top_fraction <= 0.9)) {
    return MakeError(ErrorCode::kInvalidArgument, "top must be within [0.2, 0.9]");
  }
  if (a.left_fraction != -1.0) state_.layout.left_fraction = a.left_fraction;
  if (a.top_fraction != -1.0) state_.layout.top_fraction = a.top_fraction;
  return Status::Ok();
}

Status Controller::Handle(const actions::SetSetting& a) {
  return SetSetting(state_.settings, a.key, a.value);
}

Status Controller::Handle(const actions::SaveSettings&) {
  if (state_.config_dir.empty()) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "settings are not persisted in this session (off-screen without --config-dir)");
  }
  state_.save_requested = true;
  return Status::Ok();
}

Status Controller::Handle(const actions::SetViewPreset& a) {
  static const char* kPresets[] = {"iso", "top", "front", "side", "camera", "flowers"};
  if (std::find_if(std::begin(kPresets), std::end(kPresets),
                   [&](const char* p) { return a.preset == p; }) == std::end(kPresets)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "unknown view preset '" + a.preset + "' (iso, top, front, side, camera, flowers)");
  }
  state_.scene_view.revision++;
  state_.scene_view.preset = a.preset;
  state_.scene_view.is_orbit = false;
  return Status::Ok();
}

Status Controller::Handle(const actions::OrbitView& a) {
  if (!(a.zoom > 0.01 && a.zoom < 100.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "zoom must be within (0.01, 100)");
  }
  state_.scene_view.revision++;
  state_.scene_view.azimuth_deg = a.azimuth_deg;
  state_.scene_view.elevation_deg = a.elevation_deg;
  state_.scene_view.zoom = a.zoom;
  state_.scene_view.is_orbit = true;
  return Status::Ok();
}

Status Controller::Handle(const actions::SelectFlower& a) {
  if (a.id < -1) return MakeError(ErrorCode::kInvalidArgument, "flower id must be -1 or more");
  state_.selection.flower_id = a.id;
  return Status::Ok();
}

Status Controller::Handle(const actions::SelectLocatedFlower& a) {
  if (a.index < 0) return MakeError(ErrorCode::kInvalidArgument, "the index of a located flower must be 0 or more");
  int seen = 0;
  for (const auto& f : state_.pair.flowers) {
    if (!f.located) continue;
    if (seen++ == a.index) {
      state_.selection.flower_id = f.id;
      return Status::Ok();
    }
  }
  return MakeError(ErrorCode::kNotFound, "the last view pair has " + std::to_string(seen) + " located flowers, no #" +
                                             std::to_string(a.index) + " among them");
}

Status Controller::Handle(const actions::SelectFlowerAt& a) {
  const auto& latest = state_.camera.latest;
  if (!latest || !latest->detections) {
    return MakeError(ErrorCode::kFailedPrecondition, "no detected flowers to select");
  }
  // The flower whose outline holds the point; a click just outside its outline (within 6 px)
  // still counts, since outlines are thin; elsewhere the selection clears.
  const cv::Point2f point(static_cast<float>(a.u), static_cast<float>(a.v));
  int best = -1;
  double best_distance = 6.0;
  for (const auto& f : latest->detections->flowers) {
    if (f.contour.size() < 3) continue;
    const double signed_distance = cv::pointPolygonTest(f.contour, point, true);
    const double outside = signed_distance >= 0 ? 0.0 : -signed_distance;
    if (outside < best_distance || (outside == 0.0 && best_distance == 0.0)) {
      best_distance = outside;
      best = f.id;
    }
  }
  state_.selection.flower_id = best;
  return Status::Ok();
}

Status Controller::Handle(const actions::CancelTask& a) {
  if (!tasks_.Cancel(a.task_id)) {
    return MakeError(ErrorCode::kNotFound, a.task_id == -1 ? "no cancellable task is running"
                                                           : "no running task " + std::to_string(a.task_id));
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::DismissToasts&) {
  state_.toasts.clear();
  return Status::Ok();
}

Status Controller::Handle(const actions::RunFrameBenchmark& a) {
  if (a.frames < 1 || a.frames > 100000) {
    return MakeError(ErrorCode::kInvalidArgument, "frames must be within [1, 100000]");
  }
  FrameBenchmark& bench = state_.benchmark;
  bench = FrameBenchmark{};
  bench.running = true;
  bench.frames_wanted = a.frames;
  bench.start_clock_s = state_.clock_s;
  bench.camera_frames_at_start = state_.camera.stats.frames_captured;
  bench.load_at_start = LoadAverages();
  return Status::Ok();
}

}  // namespace anthesis::gui

namespace anthesis::gui {

void Controller::InstallRig(std::shared_ptr<const robot::RigProfile> profile) {
  jogs_held_.clear();
  reported_link_.clear();
  reported_alarm_.clear();
  services_.machine.Reset();
  services_.camera.Close();  // a simulated camera belongs to the old rig
  state_.rig = MakeRigState(profile);
  if (!profile) return;
  // The simulated rig: GRBL emulators on ptys, reached through the real serial driver.
  const Status simulated = services_.machine.StartSimulation(*profile, services_.sim_time_scale);
  if (!simulated.ok()) state_.Notify(Severity::kError, simulated.error().message);
  for (auto& c : state_.rig.controllers) {
    const std::string port = services_.machine.EmulatorPort(c.name);
    if (!port.empty()) c.port = port;
  }
  const AxisPositions home = HomePositions(*profile);
  for (auto& c : state_.rig.controllers) {
    if (c.role != "gantry") continue;
    for (auto& a : c.axes) {
      if (auto it = home.find(a.letter); it != home.end()) a.position = it->second;
    }
  }
  BuildRigStructure(*profile, state_.scene);
  UpdateRigPose(*profile, home, ArmPointsInCarriage(), state_.scene);
  posed_once_ = false;  // the next status report poses the new rig
  services_.gantry_position->Set(home);
  state_.scene_view.revision++;  // frame the new rig with the current preset
  state_.scene_view.is_orbit = false;
  state_.Notify(Severity::kInfo, "rig '" + profile->name + "' loaded from " + profile->source.string(), false);
}

Status Controller::Handle(const actions::LoadRig& a) {
  if (tasks_.AnyRunning("Load rig")) return MakeError(ErrorCode::kFailedPrecondition, "a rig is already loading");
  const std::string name = a.profile;
  tasks_.Start("Load rig", [this, name](const Progress&) -> Expected<StateUpdate> {
    auto profile = robot::LoadRigProfile(robot::RigProfilePath(name));
    if (!profile.ok()) return profile.error();
    auto shared = std::make_shared<const robot::RigProfile>(std::move(profile).value());
    return StateUpdate([this, shared](AppState&) { InstallRig(shared); });
  }, false);
  return Status::Ok();
}

}  // namespace anthesis::gui

namespace anthesis::gui {

namespace {

CameraOptions CameraOptionsFrom(const Settings& s) {
  CameraOptions o;
  o.detection = s.detection_enabled;
  o.species = s.species == "chrysanthemum" ? vision::Species::kChrysanthemum : vision::Species::kCantaloupe;
  o.overlay.mask_tint = s.show_mask;
  o.overlay.stamen_tint = s.show_mask && s.show_stamens;
  o.overlay.contours = s.show_contours;
  o.overlay.ellipses = s.show_ellipses;
  o.overlay.pistils = s.show_pistils;
  o.overlay.arrows = s.show_arrows;
  o.overlay.stamen_centroids = s.show_stamens;
  o.overlay.labels = false;  // the panel draws ids and scores as text
  return o;
}

}  // namespace

void Controller::UpdateCamera() {
  CameraOptions wanted = CameraOptionsFrom(state_.settings);
  // A printed board in front of the camera has no flowers: spare the detector's time.
  if (IsBoardSpec(state_.camera.source) || IsRigBoardSpec(state_.camera.source) || IsStereoBoardSpec(state_.camera.source) ||
      IsArmBoardSpec(state_.camera.source)) {
    wanted.detection = false;
  }
  if (!camera_options_sent_ || !wanted.SameDetection(sent_camera_options_) ||
      !wanted.SameOverlay(sent_camera_options_)) {
    services_.camera.SetOptions(wanted);
    sent_camera_options_ = wanted;
    camera_options_sent_ = true;
  }
  state_.camera.stats = services_.camera.Stats();
  state_.camera.latest = services_.camera.Latest();
  if (state_.camera.stats.error != reported_camera_error_) {
    reported_camera_error_ = state_.camera.stats.error;
    if (!reported_camera_error_.empty()) state_.Notify(Severity::kError, "camera: " + reported_camera_error_);
  }
}

Status Controller::Handle(const actions::OpenCamera& a) {
  ANTHESIS_RETURN_IF_ERROR(CheckSourceSpec(a.source));
  if (tasks_.AnyRunning("Open camera")) return MakeError(ErrorCode::kFailedPrecondition, "a camera is already opening");
  SimCameraRequest request;
  request.profile = state_.rig.profile;
  request.camera = SimulatedCameraName(a.source);
  request.species = CameraOptionsFrom(state_.settings).species;
  request.seed = static_cast<uint64_t>(state_.settings.sim_seed);
  request.fps = state_.settings.sim_camera_fps;
  request.position = services_.gantry_position;
  request.arm_joints = services_.arm_joints;
  if (auto board = calibration::ParseChessboardSpec(state_.settings.calib_board, state_.settings.calib_square_mm);
      board.ok()) {
    request.board_cols = board->cols;
    request.board_rows = board->rows;
    request.board_square_mm = board->square_mm;
  }
  const std::string spec = a.source;
  // Opening can take a moment (a device, a renderer's ray table, a new world): on a worker.
  tasks_.Start("Open camera", [this, spec, request](const Progress& progress) -> Expected<StateUpdate> {
    progress.Report(0.2, spec);
    std::unique_ptr<robot::CameraSource> source;
    auto placed = std::make_shared<std::optional<RigBoardTarget>>();
    auto arm_placed = std::make_shared<std::optional<ArmBoardTarget>>();
    {
      std::lock_guard lock(services_.sim_world_mutex);
      RigBoardTarget target;
      ArmBoardTarget arm_target;
      auto opened = OpenFrameSource(spec, request, &services_.sim_world, &target, &arm_target);
      if (IsRigBoardSpec(spec)) *placed = target;
      if (IsArmBoardSpec(spec) && opened.ok()) *arm_placed = arm_target;
      if (!opened.ok()) return opened.error();
      source = std::move(opened).value();
      if (IsSimulatedSpec(spec)) {
        std::lock_guard frame_lock(services_.sim_frame_mutex);
        services_.sim_gantry_from_world = services_.sim_world.gantry_from_world;
      }
    }
    auto holder = std::make_shared<std::unique_ptr<robot::CameraSource>>(std::move(source));
    return StateUpdate([this, holder, spec, placed, arm_placed](AppState& state) {
      services_.camera.Open(std::move(*holder));
      rig_board_ = *placed;
      arm_board_ = *arm_placed;
      state.camera.source = spec;
      state.settings.camera_source = spec;  // remembered for the next session
      reported_camera_error_.clear();
    });
  }, false);
  return Status::Ok();
}

Status Controller::Handle(const actions::CloseCamera&) {
  services_.camera.Close();
  return Status::Ok();
}

Status Controller::Handle(const actions::PauseCamera& a) {
  if (!services_.camera.Stats().open) return MakeError(ErrorCode::kFailedPrecondition, "no camera is open");
  services_.camera.SetPaused(a.paused);
  return Status::Ok();
}

Status Controller::Handle(const actions::StepCamera&) {
  const CameraStats stats = services_.camera.Stats();
  if (!stats.open) return MakeError(ErrorCode::kFailedPrecondition, "no camera is open");
  if (!stats.paused) return MakeError(ErrorCode::kFailedPrecondition, "freeze the camera before stepping");
  services_.camera.Step();
  return Status::Ok();
}

}  // namespace anthesis::gui

namespace anthesis::gui {

Status Controller::SaveResultFile(const std::string& path, const std::string& text) {
  if (path.empty()) return MakeError(ErrorCode::kInvalidArgument, "give a file to write");
  std::ofstream out(path);
  if (!out) return MakeError(ErrorCode::kIoError, "cannot write '" + path + "'");
  out << text;
  out.close();
  if (!out) return MakeError(ErrorCode::kIoError, "writing '" + path + "' failed");
  return Status::Ok();
}

std::string Controller::FrameSizeMismatch(const cv::Mat& image, const calibration::CameraModel& model) {
  if (image.cols == model.width && image.rows == model.height) return "";
  return "the camera's frames are " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
         ", its calibration is for " + std::to_string(model.width) + "x" + std::to_string(model.height);
}

}  // namespace anthesis::gui
