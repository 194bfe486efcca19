// The Controller's camera-to-rig step of the calibration wizard: the gantry is driven through
// the corners of a small box of capture poses around where it stands (every pose checked
// against the soft limits before the first move), a frame is taken at each pose once the
// machine is Idle there and the camera has settled, then the board detection and the
// camera-to-gantry solve run on a worker while the gantry returns to where it started. Each
// phase is stepped once a frame with a timeout; nothing waits on the UI thread.
#include <cmath>
#include <filesystem>

#include <opencv2/calib3d.hpp>

#include "gui/app/controller.h"
#include "gui/app/frame_sources.h"

namespace anthesis::gui {

namespace {

constexpr double kMoveTimeoutS = 120.0;
constexpr double kFrameTimeoutS = 10.0;
constexpr int64_t kSettleUs = 500000;  // a real camera frame this long after arriving shows the pose
constexpr double kArrivedMm = 0.01;

Eigen::Vector3d ToVector(const std::map<char, double>& position) {
  auto get = [&](char a) {
    auto it = position.find(a);
    return it == position.end() ? 0.0 : it->second;
  };
  return {get('X'), get('Y'), get('Z')};
}

std::string PoseText(const std::map<char, double>& position) {
  std::string out;
  char part[32];
  for (const auto& [axis, value] : position) {
    std::snprintf(part, sizeof(part), "%s%c%.1f", out.empty() ? "" : " ", axis, value);
    out += part;
  }
  return out;
}

}  // namespace

Status Controller::RequireGantryFree() const {
  if (rig_capture_.phase == RigCapture::Phase::kMoving || rig_capture_.phase == RigCapture::Phase::kSettling) {
    return MakeError(ErrorCode::kFailedPrecondition, "the camera-to-rig step is driving the gantry: cancel it first");
  }
  if (goto_.phase == GotoRun::Phase::kGantry) {
    return MakeError(ErrorCode::kFailedPrecondition, "the gantry is moving to a flower: wait or STOP");
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibRigRun& a) {
  if (rig_capture_.phase != RigCapture::Phase::kIdle) {
    return MakeError(ErrorCode::kFailedPrecondition, "the camera-to-rig step is already running");
  }
  if (pair_.phase != PairCapture::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a view pair is being taken");
  if (!std::isfinite(a.step_mm) || a.step_mm < 5.0 || a.step_mm > 200.0) {
    return MakeError(ErrorCode::kInvalidArgument, "step_mm must be within 5..200 mm");
  }
  if (!std::isfinite(a.feed) || a.feed <= 0.0) return MakeError(ErrorCode::kInvalidArgument, "feed must be a positive mm/min");
  if (!state_.rig.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  if (!state_.camera.stats.open || !state_.camera.latest) return MakeError(ErrorCode::kFailedPrecondition, "open the camera first");
  if (state_.camera.stats.paused) return MakeError(ErrorCode::kFailedPrecondition, "the camera is frozen: resume it");
  if (!jogs_held_.empty()) return MakeError(ErrorCode::kFailedPrecondition, "release the jog first");
  auto client = ConnectedClient("gantry");
  if (!client.ok()) return MakeError(ErrorCode::kFailedPrecondition, "the camera-to-rig step moves the gantry: " + client.error().message);
  const ControllerView* gantry = state_.rig.Find("gantry");
  if (gantry == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "the rig has no gantry");
  if (!gantry->homed && !gantry->position_trusted) {
    return MakeError(ErrorCode::kFailedPrecondition, "home the gantry first (the step measures commanded moves)");
  }
  if (gantry->state != "Idle") return MakeError(ErrorCode::kFailedPrecondition, "the gantry must be Idle");
  auto controller = ControllerProfile("gantry");
  if (!controller.ok()) return controller.error();

  RigCapture capture;
  auto step_camera = RigStepCamera();
  if (!step_camera.ok()) return step_camera.error();
  const robot::CameraProfile* camera = *step_camera;
  capture.camera = camera->name;
  capture.board_on_carriage = camera->mount == robot::CameraMount::kGantry;

  // The board: the wizard's session's, else the settings'.
  const std::string board_text = state_.calibration.active ? state_.calibration.board : state_.settings.calib_board;
  const double square = state_.calibration.active ? state_.calibration.square_mm : state_.settings.calib_square_mm;
  auto board = calibration::ParseChessboardSpec(board_text, square);
  if (!board.ok()) return board.error();
  capture.board = *board;
  // Intrinsics: the wizard's last solve when it fits this camera, else the profile's.
  std::string intrinsics_from = "rig profile";
  capture.model = ProfileCameraModel(*camera);
  if (state_.calibration.report) {
    const calibration::CameraModel& solved = state_.calibration.report->left.calibration.camera;
    if (solved.width == camera->width && solved.height == camera->height) {
      capture.model = solved;
      intrinsics_from = "calibration wizard";
    }
  }

  // The poses: every corner of a box of step_mm along each axis that can move that far inside
  // its soft limits, towards the inside of the travel.
  for (const auto& axis : gantry->axes) capture.start[axis.letter] = axis.position;
  std::vector<std::pair<char, double>> moves;
  std::string cannot;
  for (const robot::AxisProfile& axis : (*controller)->axes) {
    if (axis.letter != 'X' && axis.letter != 'Y' && axis.letter != 'Z') continue;
    const double at = capture.start.count(axis.letter) ? capture.start[axis.letter] : 0.0;
    if (at + a.step_mm <= axis.max) {
      moves.emplace_back(axis.letter, a.step_mm);
    } else if (at - a.step_mm >= axis.min) {
      moves.emplace_back(axis.letter, -a.step_mm);
    } else {
      cannot += std::string(cannot.empty() ? "" : ", ") + axis.letter;
    }
  }
  if (moves.size() < 2) {
    return MakeError(ErrorCode::kUnsupported,
                     "camera to gantry needs two axes that can move " + std::to_string(static_cast<int>(a.step_mm)) +
                         " mm from here (this gantry has " + std::to_string(moves.size()) + " such axis" +
                         (cannot.empty() ? "" : "; not " + cannot) + ")");
  }
  for (size_t corner = 0; corner < (size_t{1} << moves.size()); ++corner) {
    std::map<char, double> pose = capture.start;
    for (size_t k = 0; k < moves.size(); ++k) {
      if (corner & (size_t{1} << k)) pose[moves[k].first] += moves[k].second;
    }
    for (const auto& [letter, value] : pose) {
      const robot::AxisProfile* axis = (*controller)->FindAxis(letter);
      if (axis != nullptr && (value < axis->min || value > axis->max)) {
        return MakeError(ErrorCode::kUnreachable, "capture pose " + PoseText(pose) + " is outside the soft limits");
      }
    }
    capture.poses.push_back(pose);
  }
  double max_rate = 0.0;
  for (const auto& [letter, offset] : moves) {
    if (const robot::AxisProfile* axis = (*controller)->FindAxis(letter)) max_rate = std::max(max_rate, axis->max_rate);
  }
  capture.feed = max_rate > 0.0 ? std::min(a.feed, max_rate) : a.feed;
  capture.phase = RigCapture::Phase::kMoving;
  capture.phase_started_s = state_.clock_s;

  RigCalibrationView view;
  // A board origin given before the run still holds (the board has not moved).
  view.board_origin_mm = state_.calibration_rig.board_origin_mm;
  view.board_origin_std_mm = state_.calibration_rig.board_origin_std_mm;
  view.board_origin_from = state_.calibration_rig.board_origin_from;
  view.phase = "moving";
  view.camera = capture.camera;
  view.board_on_carriage = capture.board_on_carriage;
  view.intrinsics_from = intrinsics_from;
  for (const auto& pose : capture.poses) view.poses.push_back(ToVector(pose));
  view.stage = "pose 1 of " + std::to_string(capture.poses.size());
  view.revision = state_.calibration_rig.revision + 1;
  state_.calibration_rig = std::move(view);
  DescribeRigStepCamera(*camera);
  rig_capture_ = std::move(capture);
  state_.Notify(Severity::kInfo,
                "camera to rig: " + std::to_string(rig_capture_.poses.size()) + " capture poses around " + PoseText(rig_capture_.start),
                false);
  return Status::Ok();
}

Expected<const robot::CameraProfile*> Controller::RigStepCamera() const {
  if (!state_.rig.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  const robot::RigProfile& profile = *state_.rig.profile;
  const std::string spec = state_.camera.source;
  const bool simulated = IsSimulatedSpec(spec) || IsBoardSpec(spec) || IsRigBoardSpec(spec);
  const std::string named = simulated ? SimulatedCameraName(spec) : "";
  const std::string name = !named.empty() ? named : (profile.cameras.empty() ? "" : profile.cameras.front().name);
  const robot::CameraProfile* camera = profile.FindCamera(name);
  if (camera == nullptr) return MakeError(ErrorCode::kNotFound, "the rig has no camera '" + name + "'");
  return camera;
}

void Controller::DescribeRigStepCamera(const robot::CameraProfile& camera) {
  RigCalibrationView& view = state_.calibration_rig;
  view.camera = camera.name;
  view.board_on_carriage = camera.mount == robot::CameraMount::kGantry;
  view.mount_key = view.board_on_carriage ? "gantry_from_camera" : "carriage_from_camera";
  view.sim_board_origin_mm.reset();
  view.sim_mount_from_camera.reset();
  if (rig_board_ && IsRigBoardSpec(state_.camera.source) && rig_board_->camera.name == camera.name) {
    view.sim_board_origin_mm = rig_board_->OriginInMount();
    view.sim_mount_from_camera = camera.camera_from_mount.Inverse();
  }
  view.UpdatePlacement();
}

Expected<Eigen::Vector3d> Controller::ToolTipInCarriage() const {
  if (!state_.rig.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  if (state_.rig.profile->arm) {
    auto points = ArmPointsInCarriage();
    if (!points || points->empty()) return MakeError(ErrorCode::kFailedPrecondition, "the arm's kinematics give no tool point");
    return points->back();
  }
  if (state_.rig.profile->end_effector) return state_.rig.profile->end_effector->carriage_from_tool.translation;
  return MakeError(ErrorCode::kUnsupported, "the rig profile gives no tool offset (end_effector carriage_from_tool): type the board origin instead");
}

Status Controller::Handle(const actions::CalibRigTouchOff& a) {
  if (!std::isfinite(a.std_mm) || a.std_mm < 0.0 || a.std_mm > 50.0) return MakeError(ErrorCode::kInvalidArgument, "std_mm must be within 0..50 mm");
  if (rig_capture_.phase == RigCapture::Phase::kMoving || rig_capture_.phase == RigCapture::Phase::kSettling) {
    return MakeError(ErrorCode::kFailedPrecondition, "the camera-to-rig step is driving the gantry: wait for it");
  }
  auto camera = RigStepCamera();
  if (!camera.ok()) return camera.error();
  if ((*camera)->mount == robot::CameraMount::kGantry) {
    return MakeError(ErrorCode::kUnsupported, "camera '" + (*camera)->name +
                                                  "' is fixed, so its board rides on the carriage with the tool: measure the board origin on the carriage and type it (calib_rig_origin)");
  }
  auto tool = ToolTipInCarriage();
  if (!tool.ok()) return tool.error();
  auto client = ConnectedClient("gantry");
  if (!client.ok()) return MakeError(ErrorCode::kFailedPrecondition, "the touch-off reads the gantry's position: " + client.error().message);
  const ControllerView* gantry = state_.rig.Find("gantry");
  if (gantry == nullptr || gantry->state != "Idle") return MakeError(ErrorCode::kFailedPrecondition, "the gantry must be Idle at the touch-off position");
  if (!gantry->homed && !gantry->position_trusted) return MakeError(ErrorCode::kFailedPrecondition, "home the gantry first (the origin is a machine position)");
  AxisPositions position;
  for (const auto& axis : gantry->axes) position[axis.letter] = axis.position;
  RigCalibrationView& view = state_.calibration_rig;
  view.board_origin_mm = GantryFromCarriage(position) * *tool;
  view.board_origin_std_mm = a.std_mm;
  char from[200];
  std::snprintf(from, sizeof(from), "touch-off at %s, tool tip %.1f %.1f %.1f mm on the carriage", PoseText(position).c_str(), tool->x(),
                tool->y(), tool->z());
  view.board_origin_from = from;
  DescribeRigStepCamera(**camera);
  view.revision++;
  char text[96];
  std::snprintf(text, sizeof(text), "camera to rig: board origin %.2f %.2f %.2f mm (", view.board_origin_mm->x(),
                view.board_origin_mm->y(), view.board_origin_mm->z());
  state_.Notify(Severity::kInfo, text + view.board_origin_from + ")", false);
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibRigOrigin& a) {
  const Eigen::Vector3d origin(a.x, a.y, a.z);
  if (!origin.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "the board origin must be finite");
  if (!std::isfinite(a.std_mm) || a.std_mm < 0.0 || a.std_mm > 50.0) return MakeError(ErrorCode::kInvalidArgument, "std_mm must be within 0..50 mm");
  auto camera = RigStepCamera();
  if (!camera.ok()) return camera.error();
  RigCalibrationView& view = state_.calibration_rig;
  view.board_origin_mm = origin;
  view.board_origin_std_mm = a.std_mm;
  view.board_origin_from = (*camera)->mount == robot::CameraMount::kGantry ? "typed (carriage coordinates)" : "typed (gantry coordinates)";
  DescribeRigStepCamera(**camera);
  view.revision++;
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibRigCancel&) {
  RigCalibrationView& view = state_.calibration_rig;
  if (rig_capture_.phase == RigCapture::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "the camera-to-rig step is not running");
  if (rig_capture_.phase == RigCapture::Phase::kSolving) {
    tasks_.Cancel(rig_capture_.task_id);
    return Status::Ok();
  }
  rig_capture_ = RigCapture{};
  view.phase = "cancelled";
  view.error = "cancelled by the operator";
  state_.Notify(Severity::kWarning, "camera to rig: cancelled (no further moves)");
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibRigSave& a) {
  if (!state_.calibration_rig.result) return MakeError(ErrorCode::kFailedPrecondition, "nothing to save: run the camera-to-rig step first");
  if (a.path.empty()) return MakeError(ErrorCode::kInvalidArgument, "give a file to write");
  const std::string extension = std::filesystem::path(a.path).extension().string();
  const bool profile_entry = extension == ".yaml" || extension == ".yml";
  std::string text;
  if (profile_entry) {
    auto camera = state_.rig.profile ? state_.rig.profile->FindCamera(state_.calibration_rig.camera) : nullptr;
    if (camera == nullptr) return MakeError(ErrorCode::kNotFound, "the rig has no camera '" + state_.calibration_rig.camera + "'");
    auto yaml = state_.calibration_rig.ProfileCameraYaml(*camera);
    if (!yaml.ok()) return yaml.error();
    text = *yaml;
  } else {
    text = state_.calibration_rig.ResultJson().dump(2) + "\n";
  }
  ANTHESIS_RETURN_IF_ERROR(SaveResultFile(a.path, text));
  state_.calibration_rig.saved.push_back(a.path);
  state_.Notify(Severity::kInfo, "camera to rig saved to " + a.path, true);
  return Status::Ok();
}

void Controller::FailRigCalibration(const std::string& why) {
  rig_capture_ = RigCapture{};
  state_.calibration_rig.phase = "failed";
  state_.calibration_rig.error = why;
  state_.Notify(Severity::kError, "camera to rig: " + why);
}

void Controller::UpdateRigCalibration() {
  RigCapture& capture = rig_capture_;
  RigCalibrationView& view = state_.calibration_rig;
  if (capture.phase == RigCapture::Phase::kIdle) return;
  if (capture.phase == RigCapture::Phase::kSolving) {
    if (!tasks_.IsRunning(capture.task_id)) {
      // Ended without a result (its error is in the log).
      const std::string why = state_.finished_tasks.empty() ? "" : state_.finished_tasks.back().error;
      rig_capture_ = RigCapture{};
      view.phase = why.empty() || why == "cancelled" ? "cancelled" : "failed";
      view.error = why.empty() ? "cancelled" : why;
    }
    return;
  }
  if (state_.rig.stopped) return FailRigCalibration("stopped by STOP");
  const double waited = state_.clock_s - capture.phase_started_s;
  const std::map<char, double>& pose = capture.poses[capture.next];
  const size_t total = capture.poses.size();
  view.fraction = 0.8 * (static_cast<double>(capture.next) + (capture.phase == RigCapture::Phase::kSettling ? 0.5 : 0.0)) /
                  static_cast<double>(total);

  if (capture.phase == RigCapture::Phase::kMoving) {
    if (!capture.move) {
      auto client = ConnectedClient("gantry");
      if (!client.ok()) return FailRigCalibration(client.error().message);
      capture.move = (*client)->MoveTo(pose, capture.feed);
      view.stage = "pose " + std::to_string(capture.next + 1) + " of " + std::to_string(total) + ": moving to " + PoseText(pose);
    }
    if (capture.move->wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      const robot::CommandResult& result = capture.move->get();
      if (!result.ok) return FailRigCalibration("the move to " + PoseText(pose) + " failed: " + result.Describe());
      const ControllerView* gantry = state_.rig.Find("gantry");
      bool arrived = gantry != nullptr && gantry->state == "Idle";
      if (arrived) {
        for (const auto& axis : gantry->axes) {
          if (auto it = pose.find(axis.letter); it != pose.end()) arrived = arrived && std::abs(axis.position - it->second) < kArrivedMm;
        }
      }
      if (arrived) {
        capture.phase = RigCapture::Phase::kSettling;
        capture.phase_started_s = state_.clock_s;
        capture.wait_after_us = robot::NowUs() + kSettleUs;
        view.phase = "settling";
        view.stage = "pose " + std::to_string(capture.next + 1) + " of " + std::to_string(total) + ": taking the view";
      }
    }
    if (waited > kMoveTimeoutS) return FailRigCalibration("the move to " + PoseText(pose) + " did not finish in time");
    return;
  }

  // Settling: the first frame newer than the settle time (and, for the simulated board,
  // rendered exactly at the pose).
  const auto& latest = state_.camera.latest;
  const bool at_pose = latest && latest->frame.timestamp_us > capture.wait_after_us &&
                       (!rig_board_ || FrameTakenAt(latest->frame, rig_board_->CameraFromWorld(pose).translation));
  if (!at_pose) {
    if (waited > kFrameTimeoutS) return FailRigCalibration("no camera frame at " + PoseText(pose) + " in time");
    return;
  }
  if (const std::string size = FrameSizeMismatch(latest->frame.image, capture.model); !size.empty()) {
    return FailRigCalibration(size);
  }
  capture.images.push_back(latest->frame.image);
  view.visited = static_cast<int>(capture.images.size());
  view.last_view_bgr = latest->frame.image;
  view.revision++;
  capture.next++;
  capture.move.reset();
  if (capture.next < total) {
    capture.phase = RigCapture::Phase::kMoving;
    capture.phase_started_s = state_.clock_s;
    view.phase = "moving";
    return;
  }
  StartRigSolve();
}

void Controller::StartRigSolve() {
  RigCapture& capture = rig_capture_;
  RigCalibrationView& view = state_.calibration_rig;
  // Back to where the step started, while the worker solves (a checked move inside the box).
  if (auto client = ConnectedClient("gantry"); client.ok()) {
    services_.machine.Track("gantry", "back to the start of the camera-to-rig step", (*client)->MoveTo(capture.start, capture.feed));
  }
  capture.phase = RigCapture::Phase::kSolving;
  view.phase = "solving";
  view.fraction = 0.8;
  view.stage = "board detection and solve";
  std::vector<Eigen::Vector3d> positions;
  for (const auto& pose : capture.poses) positions.push_back(ToVector(pose));
  const std::vector<cv::Mat> images = capture.images;
  const calibration::CameraModel model = capture.model;
  const calibration::ChessboardSpec board = capture.board;
  const bool board_on_carriage = capture.board_on_carriage;
  capture.task_id = tasks_.Start("Camera to rig", [this, images, positions, model, board, board_on_carriage](
                                                      const Progress& progress) -> Expected<StateUpdate> {
    std::vector<RigCaptureView> views(images.size());
    std::vector<calibration::GantryObservation> observations;
    std::vector<size_t> used;
    cv::Mat last;
    for (size_t i = 0; i < images.size(); ++i) {
      if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
      progress.Report(0.7 * static_cast<double>(i) / static_cast<double>(images.size()), "board in view " + std::to_string(i + 1));
      views[i].position_mm = positions[i];
      auto found = calibration::DetectChessboard(images[i], board);
      if (!found.ok()) return found.error();
      if (!found->found) {
        views[i].note = "no complete board found";
        continue;
      }
      views[i].board_found = true;
      calibration::GantryObservation observation;
      // A camera on the carriage sees the fixed board move by -p; a fixed camera sees the
      // board on the carriage move by +p: the same model with the commanded position negated.
      observation.gantry_position_mm = board_on_carriage ? Eigen::Vector3d(-positions[i]) : positions[i];
      observation.view = calibration::BoardObservation::FromCorners("pose " + std::to_string(i + 1), images[i].size(),
                                                                    found->corners, board);
      observations.push_back(std::move(observation));
      used.push_back(i);
      last = images[i].clone();
      cv::drawChessboardCorners(last, board.PatternSize(), found->corners, true);
    }
    if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
    progress.Report(0.75, "camera to gantry solve");
    auto solved = calibration::CalibrateCameraToGantry(model, observations);
    if (!solved.ok()) return solved.error();
    for (size_t k = 0; k < used.size() && k < solved->view_rms_px.size(); ++k) views[used[k]].rms_px = solved->view_rms_px[k];
    auto result = std::make_shared<calibration::GantryCalibration>(std::move(solved).value());
    return StateUpdate([this, views, last, result](AppState& state) {
      rig_capture_ = RigCapture{};
      RigCalibrationView& v = state.calibration_rig;
      v.phase = "done";
      v.fraction = 1.0;
      v.stage.clear();
      v.views = views;
      if (!last.empty()) v.last_view_bgr = last;
      v.result = *result;
      v.UpdatePlacement();
      v.revision++;
      const Eigen::Vector3d r = RotationVectorDeg(result->camera_from_gantry);
      char text[240];
      std::snprintf(text, sizeof(text),
                    "camera to gantry: RMS %.3f px over %zu views, rotation vector %.3f %.3f %.3f deg, straight-line fit %.3f mm",
                    result->rms_px, result->view_rms_px.size(), r.x(), r.y(), r.z(), result->linear_fit_rms_mm);
      state.Notify(Severity::kInfo, text, true);
    });
  });
}

}  // namespace anthesis::gui
