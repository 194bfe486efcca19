// The Controller's view-pair capture: the first view from the live camera; then either the
// second camera of a binocular rig, or the same camera after a gantry move of the baseline
// (paper C); then disparity, depth view, point cloud and 3D flowers on a worker. Each phase is
// stepped once a frame and has a timeout; nothing waits on the UI thread.
#include <chrono>
#include <cmath>

#include "gui/app/controller.h"
#include "gui/app/frame_sources.h"
#include "gui/app/rig_geometry.h"
#include "robot/arm_kinematics.h"

namespace anthesis::gui {

namespace {

constexpr double kFrameTimeoutS = 10.0;
constexpr double kMoveTimeoutS = 120.0;
constexpr int64_t kSettleUs = 500000;  // a real camera frame this long after arriving shows the new pose

// The camera-source text of a profile camera (its `source` field).
std::string ProfileSourceSpec(const robot::CameraProfile& camera) {
  if (camera.source == "sim") return "sim:" + camera.name;
  if (camera.source.rfind("/dev/video", 0) == 0) return "v4l2:" + camera.source;
  std::error_code ec;
  if (std::filesystem::is_directory(camera.source, ec)) return "folder:" + camera.source;
  return "video:" + camera.source;
}

}  // namespace

Status Controller::Handle(const actions::CapturePair& a) {
  if (pair_.phase != PairCapture::Phase::kIdle) {
    return MakeError(ErrorCode::kFailedPrecondition, "a view pair is already being taken");
  }
  ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (!state_.rig.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  if (!state_.camera.stats.open || !state_.camera.latest) {
    return MakeError(ErrorCode::kFailedPrecondition, "open the camera first");
  }
  if (state_.camera.stats.paused) return MakeError(ErrorCode::kFailedPrecondition, "the camera is frozen: resume it");
  const robot::RigProfile& profile = *state_.rig.profile;
  PairCapture capture;
  capture.binocular = profile.stereo.has_value();
  const std::string spec = state_.camera.source;
  const std::string named = IsSimulatedSpec(spec) ? SimulatedCameraName(spec) : "";
  capture.camera = !named.empty() ? named : (profile.cameras.empty() ? "" : profile.cameras.front().name);
  if (capture.binocular && capture.camera != profile.stereo->left) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "the Camera panel must show the stereo pair's left camera '" + profile.stereo->left + "'");
  }
  if (!capture.binocular) {
    // One camera: the second view is taken after the gantry moves by the baseline along X.
    auto client = ConnectedClient("gantry");
    if (!client.ok()) return MakeError(ErrorCode::kFailedPrecondition, "a two-view pair moves the gantry: " + client.error().message);
    if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
    const ControllerView* gantry = state_.rig.Find("gantry");
    if (gantry == nullptr || gantry->state != "Idle") {
      return MakeError(ErrorCode::kFailedPrecondition, "the gantry must be Idle to take a two-view pair");
    }
    if (!gantry->homed && !gantry->position_trusted) {
      return MakeError(ErrorCode::kFailedPrecondition, "home the gantry first (the baseline is a measured move)");
    }
    const double baseline = a.baseline_mm > 0.0 ? a.baseline_mm
                            : profile.pollination ? profile.pollination->two_view_baseline_mm
                                                  : 30.0;
    const robot::AxisProfile* x_axis = profile.FindController("gantry")->FindAxis('X');
    if (x_axis == nullptr) return MakeError(ErrorCode::kUnsupported, "the gantry has no X axis to move along");
    for (const auto& axis : gantry->axes) capture.first_position[axis.letter] = axis.position;
    // Move towards +X when the travel allows it, else towards -X.
    double x = capture.first_position['X'] + baseline;
    if (x > x_axis->max) x = capture.first_position['X'] - baseline;
    if (x < x_axis->min) return MakeError(ErrorCode::kUnreachable, "the X travel is shorter than the baseline");
    capture.target = {{'X', x}};
  } else {
    const ControllerView* gantry = state_.rig.Find("gantry");
    if (gantry != nullptr) {
      for (const auto& axis : gantry->axes) capture.first_position[axis.letter] = axis.position;
    }
  }
  capture.phase = PairCapture::Phase::kFirstView;
  capture.phase_started_s = state_.clock_s;
  capture.wait_after_us = robot::NowUs();
  pair_ = std::move(capture);
  state_.pair.phase = "first_view";
  state_.pair.fraction = 0.05;
  state_.pair.error.clear();
  state_.pair.binocular = pair_.binocular;
  return Status::Ok();
}

void Controller::FailPair(const std::string& why) {
  pair_ = PairCapture{};
  state_.pair.phase = "failed";
  state_.pair.fraction = 0.0;
  state_.pair.error = why;
  state_.Notify(Severity::kError, "view pair: " + why);
}

void Controller::UpdatePair() {
  // Reachability depends on where the carriage and the arm are: re-planned once they stop.
  std::vector<double> pose_key(state_.rig.arm_joints_deg.begin(), state_.rig.arm_joints_deg.end());
  bool still = true;
  for (const ControllerView& c : state_.rig.controllers) {
    still = still && c.state != "Run" && c.state != "Jog" && c.state != "Home";
    if (c.name == "gantry") {
      for (const auto& axis : c.axes) pose_key.push_back(axis.position);
    }
  }
  if (selected_for_path_ != state_.selection.flower_id || (still && pose_key != reach_pose_key_)) {
    reach_pose_key_ = pose_key;
    RefreshSceneFlowers();
  }
  if (pair_.phase == PairCapture::Phase::kComputing && !tasks_.AnyRunning("Depth from view pair")) {
    // The worker ended without a result (its error is already in the log).
    const std::string why = state_.finished_tasks.empty() ? "the computation failed" : state_.finished_tasks.back().error;
    pair_ = PairCapture{};
    state_.pair.phase = "failed";
    state_.pair.error = why.empty() ? "cancelled" : why;
    return;
  }
  if (pair_.phase == PairCapture::Phase::kIdle || pair_.phase == PairCapture::Phase::kComputing) return;
  const double waited = state_.clock_s - pair_.phase_started_s;
  const auto& latest = state_.camera.latest;
  const robot::RigProfile& profile = *state_.rig.profile;
  const robot::CameraProfile* camera = profile.FindCamera(pair_.camera);
  if (camera == nullptr) return FailPair("the rig has no camera '" + pair_.camera + "'");

  if (pair_.phase == PairCapture::Phase::kFirstView) {
    if (latest && latest->frame.timestamp_us > pair_.wait_after_us &&
        FrameAt(latest->frame, *camera, pair_.first_position)) {
      pair_.first = latest;
      if (pair_.binocular) {
        // The right view comes from its own source, at the same gantry position.
        PairInput input;
        input.first_bgr = latest->frame.image;
        input.first_camera = ProfileCameraModel(*camera);
        const robot::CameraProfile* right = profile.FindCamera(profile.stereo->right);
        if (right == nullptr) return FailPair("the rig has no camera '" + profile.stereo->right + "'");
        input.second_camera = ProfileCameraModel(*right);
        auto right_from_left = profile.RightFromLeft();
        if (!right_from_left.ok()) return FailPair(right_from_left.error().message);
        input.second_from_first = *right_from_left;
        input.gantry_from_first_camera = GantryFromCamera(*camera, pair_.first_position);
        input.binocular = true;
        const std::string spec = IsSimulatedSpec(state_.camera.source) ? "sim:" + right->name : ProfileSourceSpec(*right);
        return StartPairCompute(std::move(input), spec);
      }
      auto client = ConnectedClient("gantry");
      if (!client.ok()) return FailPair(client.error().message);
      pair_.move = (*client)->MoveTo(pair_.target);
      pair_.phase = PairCapture::Phase::kMoving;
      pair_.phase_started_s = state_.clock_s;
      state_.pair.phase = "moving";
      state_.pair.fraction = 0.2;
    } else if (waited > kFrameTimeoutS) {
      return FailPair("no camera frame at the gantry's position in " + std::to_string(static_cast<int>(kFrameTimeoutS)) +
                      " s");
    }
    return;
  }

  if (pair_.phase == PairCapture::Phase::kMoving) {
    if (state_.rig.stopped) return FailPair("stopped by STOP");
    if (pair_.move && pair_.move->wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      const robot::CommandResult& result = pair_.move->get();
      if (!result.ok) return FailPair("the baseline move failed: " + result.Describe());
      pair_.move.reset();
    }
    const ControllerView* gantry = state_.rig.Find("gantry");
    if (!pair_.move && gantry != nullptr && gantry->state == "Idle") {
      bool arrived = true;
      for (const auto& axis : gantry->axes) {
        if (auto it = pair_.target.find(axis.letter); it != pair_.target.end()) {
          arrived = arrived && std::abs(axis.position - it->second) < 0.01;
        }
      }
      if (arrived) {
        pair_.phase = PairCapture::Phase::kSecondView;
        pair_.phase_started_s = state_.clock_s;
        pair_.wait_after_us = robot::NowUs() + kSettleUs;
        state_.pair.phase = "second_view";
        state_.pair.fraction = 0.4;
      }
    }
    if (waited > kMoveTimeoutS) return FailPair("the baseline move did not finish in time");
    return;
  }

  // Second view of a one-camera pair.
  std::map<char, double> second_position;
  if (const ControllerView* gantry = state_.rig.Find("gantry")) {
    for (const auto& axis : gantry->axes) second_position[axis.letter] = axis.position;
  }
  // A simulated frame says where it was rendered from: take the first one rendered at the
  // arrival pose (a frame started during the move would shorten the baseline).
  const bool at_pose = latest && latest->frame.timestamp_us > pair_.wait_after_us &&
                       FrameAt(latest->frame, *camera, second_position);
  if (at_pose) {
    PairInput input;
    input.first_bgr = pair_.first->frame.image;
    input.second_bgr = latest->frame.image;
    input.first_camera = ProfileCameraModel(*camera);
    input.second_camera = input.first_camera;
    const Rigid3 gantry_from_first = GantryFromCamera(*camera, pair_.first_position);
    const Rigid3 gantry_from_second = GantryFromCamera(*camera, second_position);
    if (FrameHasPose(pair_.first->frame) && FrameHasPose(latest->frame)) {
      // Both rendered at known poses (checked above): the motion between them is exact.
      input.second_from_first = latest->frame.camera_from_world * pair_.first->frame.camera_from_world.Inverse();
    } else {
      input.second_from_first = gantry_from_second.Inverse() * gantry_from_first;
    }
    input.gantry_from_first_camera = gantry_from_first;
    input.detections = pair_.first->detections;
    StartPairCompute(std::move(input), "");
  } else if (waited > kFrameTimeoutS) {
    char why[160];
    std::snprintf(why, sizeof(why), "no camera frame at the new position after the move (pose gap %.2f mm)",
                  pair_.last_pose_gap_mm);
    FailPair(why);
  }
}

bool Controller::FrameAt(const robot::Frame& frame, const robot::CameraProfile& camera,
                         const std::map<char, double>& position) {
  if (!FrameHasPose(frame)) return true;  // a real camera: the settle time after arriving has to do
  std::optional<Rigid3> gantry_from_world;
  {
    std::lock_guard lock(services_.sim_frame_mutex);
    gantry_from_world = services_.sim_gantry_from_world;
  }
  if (!gantry_from_world) return true;
  const Eigen::Vector3d expected = GantryFromCamera(camera, position).translation;
  const Eigen::Vector3d seen = *gantry_from_world * frame.camera_from_world.Inverse().translation;
  pair_.last_pose_gap_mm = (expected - seen).norm();
  return pair_.last_pose_gap_mm < 0.05;
}

void Controller::StartPairCompute(PairInput input, const std::string& second_view_spec) {
  pair_.phase = PairCapture::Phase::kComputing;
  state_.pair.phase = "computing";
  state_.pair.fraction = 0.6;
  SimCameraRequest request;
  request.profile = state_.rig.profile;
  request.camera = SimulatedCameraName(second_view_spec);
  request.species = state_.settings.species == "chrysanthemum" ? vision::Species::kChrysanthemum
                                                               : vision::Species::kCantaloupe;
  request.seed = static_cast<uint64_t>(state_.settings.sim_seed);
  request.fps = 0.0;
  request.position = services_.gantry_position;
  input.species = request.species;
  tasks_.Start("Depth from view pair", [this, input, second_view_spec, request](const Progress& progress) mutable
                   -> Expected<StateUpdate> {
    if (!second_view_spec.empty()) {
      progress.Report(0.02, "second camera");
      std::unique_ptr<robot::CameraSource> source;
      {
        std::lock_guard lock(services_.sim_world_mutex);
        auto opened = OpenFrameSource(second_view_spec, request, &services_.sim_world);
        if (!opened.ok()) return opened.error();
        source = std::move(opened).value();
      }
      auto frame = source->Next(std::chrono::milliseconds(5000));
      if (!frame.ok()) return frame.error();
      input.second_bgr = frame->image;
    }
    auto result = LocatePair(input, progress);
    if (!result.ok()) return result.error();
    auto shared = std::make_shared<PairResult>(std::move(result).value());
    return StateUpdate([this, shared](AppState& state) {
      pair_ = PairCapture{};
      PairView& view = state.pair;
      view.phase = "done";
      view.fraction = 1.0;
      view.revision++;
      view.depth_bgr = shared->depth_bgr;
      view.flowers = shared->flowers;
      view.baseline_mm = shared->baseline_mm;
      view.density = shared->density;
      view.max_disparity_px = shared->max_disparity_px;
      view.disparity_ms = shared->disparity_ms;
      view.locate_ms = shared->locate_ms;
      view.total_ms = shared->total_ms;
      view.cloud_points = shared->cloud ? shared->cloud->points.size() : 0;
      state.scene.cloud = shared->cloud;
      state.scene.cloud_revision++;
      RefreshSceneFlowers();
      int located = 0;
      for (const auto& f : view.flowers) located += f.located ? 1 : 0;
      char text[160];
      std::snprintf(text, sizeof(text), "view pair: %d of %zu flowers located, baseline %.1f mm, %zu points, %.0f ms",
                    located, view.flowers.size(), view.baseline_mm, view.cloud_points, view.total_ms);
      state.Notify(Severity::kInfo, text, false);
    });
  });
}

void Controller::ApplyReach(SceneFlower& marker, const ReachResult* reach) {
  if (reach != nullptr) {
    for (const MarkerReach& m : reach->markers) {
      if (m.flower_id != marker.id) continue;
      marker.reachable = m.reachable;
      marker.checking = false;
      marker.reach_note = m.note;
      return;
    }
  }
  marker.reachable = false;
  marker.checking = true;
  marker.reach_note = "checking";
}

void Controller::UpdateReach() {
  std::optional<ReachResult> result = reach_checker_.TakeResult();
  if (!result) return;
  ReachStatus& status = state_.scene.reach;
  // Only the newest request's answer, and only while the rig and flowers are as it was made
  // from (a move or a new pair since then has submitted, or will submit, a newer one).
  if (result->request != reach_request_ || !result->inputs.SameAs(CurrentPlanningInputs())) {
    status.stale_dropped++;
    if (result->request == reach_request_) {
      // The newest check is stale: check again once the rig is at rest (even at the same pose).
      reach_submitted_.reset();
      reach_pose_key_.clear();
    }
    return;
  }
  reach_ = std::move(result);
  status.applied++;
  status.last_check_ms = reach_->check_ms;
  status.applied_frame = state_.frame.frame_count;
  status.checking = 0;
  for (SceneFlower& marker : state_.scene.flowers) {
    ApplyReach(marker, &*reach_);
    status.checking += marker.checking ? 1 : 0;
  }
  state_.scene.flowers_revision++;
}

void Controller::RefreshSceneFlowers() {
  selected_for_path_ = state_.selection.flower_id;
  SceneContent& scene = state_.scene;
  scene.flowers.clear();
  scene.approach_path.clear();
  scene.reach.checking = 0;
  // With an arm, reachable = the approach planner finds a straight, clear approach from the
  // carriage's current position (checked on the reach worker); else inside the tool's workspace box.
  const bool plans = state_.rig.profile && state_.rig.profile->arm && state_.rig.profile->pollination;
  const ReachResult* reach = nullptr;
  if (plans) {
    PlanningInputs inputs = CurrentPlanningInputs();
    if (reach_ && reach_->inputs.SameAs(inputs)) {
      reach = &*reach_;
    } else if (!reach_submitted_ || !reach_submitted_->SameAs(inputs)) {
      reach_submitted_ = inputs;
      reach_request_ = reach_checker_.Submit(std::move(inputs));
      scene.reach.requests++;
      scene.reach.submitted_frame = state_.frame.frame_count;
    }
  }
  for (const auto& f : state_.pair.flowers) {
    if (!f.located) continue;
    SceneFlower marker;
    marker.id = f.id;
    marker.pistil = f.pistil;
    marker.growth_axis = f.growth_axis;
    marker.covariance = f.covariance;
    marker.radius_mm = f.radius_mm;
    if (plans) {
      ApplyReach(marker, reach);
      scene.reach.checking += marker.checking ? 1 : 0;
    } else {
      marker.reachable = !scene.has_workspace || ((f.pistil.array() >= scene.workspace.min.array()).all() &&
                                                  (f.pistil.array() <= scene.workspace.max.array()).all());
      marker.reach_note = marker.reachable ? "inside the workspace" : "outside the workspace";
    }
    marker.selected = f.id == state_.selection.flower_id;
    scene.flowers.push_back(marker);
    if (marker.selected && state_.goto_plan.ok && state_.goto_plan.flower_id == f.id) {
      scene.approach_path = state_.goto_plan.path;  // the planned gantry + arm motion
    } else if (marker.selected && state_.rig.profile) {
      // The planned straight approach along the growth axis: from the approach start to the
      // standoff (pollination), or from above down to the stamen (picking).
      const auto& profile = *state_.rig.profile;
      if (profile.pollination) {
        const double standoff = profile.pollination->standoff_mm;
        const double start = standoff + profile.pollination->approach_distance_mm;
        scene.approach_path = {f.pistil + start * f.growth_axis, f.pistil + standoff * f.growth_axis};
      } else if (profile.picking) {
        scene.approach_path = {f.pistil + Eigen::Vector3d(0, 0, profile.picking->approach_height_mm), f.pistil};
      }
    }
  }
  scene.flowers_revision++;
}

}  // namespace anthesis::gui
