#include "gui/app/app_state.h"

#include <cmath>

namespace anthesis::gui {

namespace {
constexpr size_t kMaxLogEntries = 500;
}

const char* DockAreaName(DockArea area) {
  switch (area) {
    case DockArea::kLeft: return "left";
    case DockArea::kRight: return "right";
    case DockArea::kBottomLeft: return "bottom_left";
    case DockArea::kBottomRight: return "bottom_right";
  }
  return "left";
}

Expected<DockArea> ParseDockArea(const std::string& name) {
  for (DockArea area : kAllDockAreas) {
    if (name == DockAreaName(area)) return area;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown dock area '" + name + "' (left, right, bottom_left, bottom_right)");
}

const char* SeverityName(Severity severity) {
  switch (severity) {
    case Severity::kInfo: return "info";
    case Severity::kWarning: return "warning";
    case Severity::kError: return "error";
  }
  return "info";
}

const char* TaskStatusName(TaskStatus status) {
  switch (status) {
    case TaskStatus::kRunning: return "running";
    case TaskStatus::kDone: return "done";
    case TaskStatus::kFailed: return "failed";
    case TaskStatus::kCancelled: return "cancelled";
  }
  return "running";
}

void AppState::Notify(Severity severity, std::string text, bool toast) {
  Notice notice{next_notice_id++, severity, std::move(text), clock_s};
  if (toast || severity != Severity::kInfo) toasts.push_back(notice);
  log.push_back(std::move(notice));
  while (log.size() > kMaxLogEntries) log.pop_front();
}

namespace {

nlohmann::json NoticeJson(const Notice& n) {
  return {{"id", n.id}, {"severity", SeverityName(n.severity)}, {"text", n.text}, {"time_s", n.time_s}};
}

}  // namespace

nlohmann::json CameraView::ToJson() const {
  nlohmann::json j;
  j["source"] = source;
  j["open"] = stats.open;
  j["paused"] = stats.paused;
  j["description"] = stats.description;
  j["error"] = stats.error;
  j["capture_fps"] = stats.capture_fps;
  j["detect_fps"] = stats.detect_fps;
  j["frames_captured"] = stats.frames_captured;
  j["frames_processed"] = stats.frames_processed;
  j["frames_dropped"] = stats.frames_dropped;
  j["sequence"] = latest ? latest->sequence : 0;
  j["frame_sequence"] = latest ? latest->frame.sequence : 0;
  j["width"] = latest ? latest->frame.image.cols : 0;
  j["height"] = latest ? latest->frame.image.rows : 0;
  j["detect_ms"] = latest ? latest->detect_ms : 0.0;
  if (latest) {
    const Eigen::Vector3d c = latest->frame.camera_from_world.Inverse().translation;
    j["camera_in_world_mm"] = {c.x(), c.y(), c.z()};
  }
  j["detection_error"] = latest ? latest->detection_error : "";
  if (latest) {
    const auto& o = latest->drawn_with;
    j["drawn_with"] = {{"detection", o.detection},
                       {"species", vision::SpeciesName(o.species)},
                       {"mask", o.overlay.mask_tint},
                       {"contours", o.overlay.contours},
                       {"ellipses", o.overlay.ellipses},
                       {"pistils", o.overlay.pistils},
                       {"arrows", o.overlay.arrows},
                       {"stamens", o.overlay.stamen_centroids}};
  }
  nlohmann::json flowers = nlohmann::json::array();
  if (latest && latest->detections) {
    for (const auto& f : latest->detections->flowers) {
      nlohmann::json flower = {{"id", f.id},
                               {"bbox", {f.bbox.x, f.bbox.y, f.bbox.width, f.bbox.height}},
                               {"area_px", f.area_px},
                               {"pistil", {f.pistil.x, f.pistil.y}},
                               {"pistil_found", f.pistil_found},
                               {"centre", {f.ellipse.centre.x, f.ellipse.centre.y}},
                               {"axes", {f.ellipse.semi_major_px, f.ellipse.semi_minor_px}},
                               {"angle_deg", f.ellipse.angle_deg},
                               {"orientation_deg", std::isfinite(f.orientation_deg) ? nlohmann::json(f.orientation_deg)
                                                                                    : nlohmann::json(nullptr)},
                               {"tilt_deg", f.tilt_deg},
                               {"score", f.score}};
      if (f.stamen_centroid) flower["stamen"] = {f.stamen_centroid->x, f.stamen_centroid->y};
      flowers.push_back(flower);
    }
  }
  j["flowers"] = flowers;
  return j;
}

nlohmann::json PairView::ToJson() const {
  nlohmann::json j = {{"phase", phase},
                      {"fraction", fraction},
                      {"error", error},
                      {"binocular", binocular},
                      {"revision", revision},
                      {"baseline_mm", baseline_mm},
                      {"density", density},
                      {"max_disparity_px", max_disparity_px},
                      {"disparity_ms", disparity_ms},
                      {"locate_ms", locate_ms},
                      {"total_ms", total_ms},
                      {"cloud_points", cloud_points},
                      {"depth_width", depth_bgr.cols},
                      {"depth_height", depth_bgr.rows}};
  nlohmann::json list = nlohmann::json::array();
  int located = 0;
  for (const auto& f : flowers) {
    located += f.located ? 1 : 0;
    list.push_back({{"id", f.id},
                    {"located", f.located},
                    {"status", f.status},
                    {"pistil_mm", {f.pistil.x(), f.pistil.y(), f.pistil.z()}},
                    {"growth_axis", {f.growth_axis.x(), f.growth_axis.y(), f.growth_axis.z()}},
                    {"sigma_mm", {std::sqrt(f.covariance(0, 0)), std::sqrt(f.covariance(1, 1)), std::sqrt(f.covariance(2, 2))}},
                    {"depth_mm", f.depth_mm},
                    {"disparity_px", f.disparity_px},
                    {"disparity_sigma_px", f.disparity_sigma_px},
                    {"axis_source", f.axis_source}});
  }
  j["flowers"] = list;
  j["located"] = located;
  return j;
}

nlohmann::json GotoPlanView::ToJson() const {
  auto axes = [](const std::map<char, double>& m) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [axis, value] : m) j[std::string(1, axis)] = value;
    return j;
  };
  nlohmann::json path_json = nlohmann::json::array();
  for (const auto& p : path) path_json.push_back({p.x(), p.y(), p.z()});
  return {{"flower_id", flower_id},
          {"ok", ok},
          {"reason", reason},
          {"gantry_from", axes(gantry_from)},
          {"gantry_to", axes(gantry_to)},
          {"gantry_moves", gantry_moves},
          {"arm_joints_deg", arm_joints_deg},
          {"arm_line", arm_line},
          {"path", path_json},
          {"min_clearance_mm", min_clearance_mm},
          {"arm_sweep_clearance_mm", arm_sweep_clearance_mm},
          {"plan_ms", plan_ms},
          {"phase", phase},
          {"error", error}};
}

nlohmann::json AppState::ToJson() const {
  nlohmann::json j;
  j["clock_s"] = clock_s;
  j["settings"] = SettingsToJson(settings);
  nlohmann::json panels_json = nlohmann::json::object();
  for (const auto& [id, panel] : panels) {
    panels_json[id] = {{"visible", panel.visible}, {"area", DockAreaName(panel.area)}};
  }
  j["panels"] = panels_json;
  nlohmann::json front = nlohmann::json::object();
  for (const auto& [area, id] : layout.front_panel) front[DockAreaName(area)] = id;
  j["layout"] = {{"left_fraction", layout.left_fraction},
                 {"top_fraction", layout.top_fraction},
                 {"front", front}};
  j["config_dir"] = config_dir;
  j["rig"] = rig.ToJson();
  j["scene"] = scene.ToJson();
  j["camera"] = camera.ToJson();
  j["pair"] = pair.ToJson();
  j["calibration"] = calibration.ToJson();
  j["calibration_rig"] = calibration_rig.ToJson();
  j["calibration_handeye"] = calibration_handeye.ToJson();
  j["goto"] = goto_plan.ToJson();
  j["frame"] = {{"count", frame.frame_count},
                {"fps", frame.fps},
                {"last_ms", frame.last_ms},
                {"p50_ms", frame.p50_ms},
                {"p95_ms", frame.p95_ms}};
  j["benchmark"] = {{"running", benchmark.running},
                    {"frames", benchmark.frames},
                    {"p50_ms", benchmark.p50_ms},
                    {"p95_ms", benchmark.p95_ms},
                    {"max_ms", benchmark.max_ms},
                    {"mean_fps", benchmark.mean_fps},
                    {"scene_p50_ms", benchmark.scene_p50_ms},
                    {"ui_p50_ms", benchmark.ui_p50_ms},
                    {"camera_fps", benchmark.camera_fps},
                    {"vertices_p50", benchmark.vertices_p50},
                    {"draw_commands_p50", benchmark.draw_commands_p50},
                    {"load_at_start", benchmark.load_at_start},
                    {"load_at_end", benchmark.load_at_end}};
  for (const auto& [name, q] : benchmark.stages) {
    j["benchmark"]["stages"][name] = {{"p50_ms", q.p50_ms}, {"p95_ms", q.p95_ms}, {"max_ms", q.max_ms}};
  }
  j["scene_view"] = {{"revision", scene_view.revision},
                     {"preset", scene_view.preset},
                     {"azimuth_deg", scene_view.azimuth_deg},
                     {"elevation_deg", scene_view.elevation_deg},
                     {"zoom", scene_view.zoom}};
  j["selection"] = {{"flower_id", selection.flower_id}};
  auto task_json = [](const TaskView& t) {
    return nlohmann::json{{"id", t.id},
                          {"name", t.name},
                          {"fraction", t.fraction},
                          {"stage", t.stage},
                          {"status", TaskStatusName(t.status)},
                          {"cancellable", t.cancellable},
                          {"error", t.error},
                          {"elapsed_s", t.elapsed_s}};
  };
  nlohmann::json tasks_json = nlohmann::json::array();
  for (const auto& t : tasks) tasks_json.push_back(task_json(t));
  j["tasks"] = tasks_json;
  nlohmann::json finished_json = nlohmann::json::array();
  for (const auto& t : finished_tasks) finished_json.push_back(task_json(t));
  j["finished_tasks"] = finished_json;
  nlohmann::json toasts_json = nlohmann::json::array();
  for (const auto& n : toasts) toasts_json.push_back(NoticeJson(n));
  j["toasts"] = toasts_json;
  // The log's tail is enough for a dump; the Log panel shows it all.
  nlohmann::json log_json = nlohmann::json::array();
  const size_t first = log.size() > 50 ? log.size() - 50 : 0;
  for (size_t i = first; i < log.size(); ++i) log_json.push_back(NoticeJson(log[i]));
  j["log"] = log_json;
  j["log_count"] = log.size();
  nlohmann::json actions_json = nlohmann::json::array();
  const size_t first_action = action_log.size() > 20 ? action_log.size() - 20 : 0;
  for (size_t i = first_action; i < action_log.size(); ++i) {
    const auto& a = action_log[i];
    actions_json.push_back(
        {{"sequence", a.sequence}, {"action", a.name}, {"ok", a.ok}, {"error", a.error}, {"time_s", a.time_s}});
  }
  j["actions"] = actions_json;
  j["quit_requested"] = quit_requested;
  j["window_focused"] = window_focused;
  return j;
}

}  // namespace anthesis::gui
