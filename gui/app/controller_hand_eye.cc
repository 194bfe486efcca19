// The Controller's hand-eye step of the calibration wizard: the board is clamped on the arm's
// flange and a rig camera watches it (eye-to-hand). From the start pose the capture poses are
// planned on a worker (gui/app/hand_eye_poses.h: the board kept in the image, every pose inside
// the joint and soft limits, all checked before the first move); then the arm is driven through
// them, a frame taken at each once the arm is Idle there and the camera has settled, and
// calibration::CalibrateHandEye solves on a worker while the arm returns to the start. Each
// phase is stepped once a frame with a timeout; nothing waits on the UI thread.
#include <cmath>

#include <opencv2/calib3d.hpp>

#include "gui/app/controller.h"
#include "gui/app/frame_sources.h"
#include "gui/app/hand_eye_poses.h"

namespace anthesis::gui {

namespace {

constexpr double kMoveTimeoutS = 120.0;
constexpr double kFrameTimeoutS = 10.0;
constexpr int64_t kSettleUs = 500000;  // a real camera frame this long after arriving shows the pose
constexpr double kArrivedDeg = 0.05;
constexpr const char* kPlanTask = "Plan hand-eye poses";
constexpr const char* kSolveTask = "Hand-eye solve";

std::array<double, 6> Degrees(const robot::JointAngles& q) {
  std::array<double, 6> out{};
  for (size_t i = 0; i < 6; ++i) out[i] = q[i] * 180.0 / M_PI;
  return out;
}

}  // namespace

Status Controller::RequireArmFree() const {
  if (hand_eye_.phase == HandEyeCapture::Phase::kMoving || hand_eye_.phase == HandEyeCapture::Phase::kSettling ||
      hand_eye_.phase == HandEyeCapture::Phase::kPlanning || hand_eye_.phase == HandEyeCapture::Phase::kStartView) {
    return MakeError(ErrorCode::kFailedPrecondition, "the hand-eye step is driving the arm: cancel it first");
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibHandEyeRun& a) {
  if (hand_eye_.phase != HandEyeCapture::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "the hand-eye step is already running");
  if (a.views < 4 || a.views > 20) return MakeError(ErrorCode::kInvalidArgument, "views must be within 4..20");
  if (!std::isfinite(a.angle_deg) || a.angle_deg < 3.0 || a.angle_deg > 40.0) return MakeError(ErrorCode::kInvalidArgument, "angle_deg must be within 3..40");
  if (!std::isfinite(a.feed) || a.feed <= 0.0) return MakeError(ErrorCode::kInvalidArgument, "feed must be a positive deg/min");
  if (!state_.rig.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  const robot::RigProfile& profile = *state_.rig.profile;
  if (!profile.arm) return MakeError(ErrorCode::kUnsupported, "this rig has no arm: the hand-eye step calibrates a camera to an arm");
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  if (!state_.camera.stats.open || !state_.camera.latest) return MakeError(ErrorCode::kFailedPrecondition, "open the camera first");
  if (state_.camera.stats.paused) return MakeError(ErrorCode::kFailedPrecondition, "the camera is frozen: resume it");
  if (!jogs_held_.empty()) return MakeError(ErrorCode::kFailedPrecondition, "release the jog first");
  ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (goto_.phase != GotoRun::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a move to a flower is running");
  const robot::ArmMount& mount = *profile.arm;
  auto client = ConnectedClient(mount.controller);
  if (!client.ok()) return MakeError(ErrorCode::kFailedPrecondition, "the hand-eye step moves the arm: " + client.error().message);
  const ControllerView* arm_view = state_.rig.Find(mount.controller);
  if (arm_view == nullptr) return MakeError(ErrorCode::kFailedPrecondition, "the rig has no arm controller '" + mount.controller + "'");
  if (!arm_view->homed && !arm_view->position_trusted) return MakeError(ErrorCode::kFailedPrecondition, "home the arm first (its joint angles give the poses)");
  if (arm_view->state != "Idle") return MakeError(ErrorCode::kFailedPrecondition, "the arm must be Idle");
  auto camera = RigStepCamera();
  if (!camera.ok()) return camera.error();
  const std::string board_text = state_.calibration.active ? state_.calibration.board : state_.settings.calib_board;
  const double square = state_.calibration.active ? state_.calibration.square_mm : state_.settings.calib_square_mm;
  auto board = calibration::ParseChessboardSpec(board_text, square);
  if (!board.ok()) return board.error();

  HandEyeCapture capture;
  capture.camera = (*camera)->name;
  capture.board = *board;
  capture.model = ProfileCameraModel(**camera);
  std::string intrinsics_from = "rig profile";
  if (state_.calibration.report) {
    const calibration::CameraModel& solved = state_.calibration.report->left.calibration.camera;
    if (solved.width == (*camera)->width && solved.height == (*camera)->height) {
      capture.model = solved;
      intrinsics_from = "calibration wizard";
    }
  }
  if (const ControllerView* gantry = state_.rig.Find("gantry")) {
    for (const auto& axis : gantry->axes) capture.gantry[axis.letter] = axis.position;
  } else {
    capture.gantry = HomePositions(profile);
  }
  HandEyePlanInput input;
  input.profile = state_.rig.profile;
  input.camera = **camera;
  input.model = capture.model;
  input.board = capture.board;
  input.gantry = capture.gantry;
  input.start = CurrentArmJoints();
  input.views = a.views;
  input.angle_deg = a.angle_deg;
  input.feed_deg_min = a.feed;

  HandEyeView view;
  view.phase = "planning";
  view.camera = capture.camera;
  view.stage = "taking the view at the start pose";
  view.revision = state_.calibration_handeye.revision + 1;
  view.mount_key = (*camera)->mount == robot::CameraMount::kGantry ? "gantry_from_camera" : "carriage_from_camera";
  if (arm_board_ && IsArmBoardSpec(state_.camera.source) && arm_board_->camera.name == capture.camera) {
    view.sim_base_from_camera = arm_board_->BaseFromCamera(capture.gantry);
    view.sim_flange_from_board = arm_board_->flange_from_board;
  }
  state_.calibration_handeye = std::move(view);
  // The start view is the first frame taken after the request (a simulated one rendered at
  // the arm's pose): the latest frame may predate the arm's last move.
  capture.plan_input = std::move(input);
  capture.phase = HandEyeCapture::Phase::kStartView;
  capture.phase_started_s = state_.clock_s;
  capture.wait_after_us = robot::NowUs();
  hand_eye_ = std::move(capture);
  state_.Notify(Severity::kInfo, "hand-eye: intrinsics from the " + intrinsics_from, false);
  return Status::Ok();
}

bool Controller::HandEyeFrameAtPose(int64_t after_us) const {
  const auto& latest = state_.camera.latest;
  if (!latest || latest->frame.timestamp_us <= after_us) return false;
  return !arm_board_ ||
         FrameTakenAt(latest->frame, arm_board_->CameraFromWorld(hand_eye_.gantry, CurrentArmJoints()).translation);
}

void Controller::StartHandEyePlanning() {
  HandEyeCapture& capture = hand_eye_;
  capture.plan_input.first_image = state_.camera.latest->frame.image;
  capture.phase = HandEyeCapture::Phase::kPlanning;
  capture.phase_started_s = state_.clock_s;
  state_.calibration_handeye.stage = "planning the capture poses";
  capture.task_id = tasks_.Start(kPlanTask, [this, input = capture.plan_input](const Progress&) -> Expected<StateUpdate> {
    auto plan = std::make_shared<Expected<HandEyePlan>>(PlanHandEyePoses(input));
    return StateUpdate([this, plan](AppState& state) {
      HandEyeView& v = state.calibration_handeye;
      if (hand_eye_.phase != HandEyeCapture::Phase::kPlanning) return;  // cancelled meanwhile
      if (!plan->ok()) return FailHandEye((*plan).error().message);
      const HandEyePlan& p = **plan;
      hand_eye_.poses = p.poses;
      hand_eye_.lines = p.lines;
      hand_eye_.back_line = p.lines.front();
      hand_eye_.next = 0;
      hand_eye_.phase = HandEyeCapture::Phase::kMoving;
      hand_eye_.phase_started_s = state.clock_s;
      v.poses_deg.clear();
      for (const auto& q : p.poses) v.poses_deg.push_back(Degrees(q));
      v.rejected = p.rejected;
      v.phase = "moving";
      v.revision++;
      state.Notify(Severity::kInfo, "hand-eye: " + std::to_string(p.poses.size()) + " capture poses (" + std::to_string(p.rejected.size()) +
                                        " candidates left out)", false);
    });
  }, false);
}

Status Controller::Handle(const actions::CalibHandEyeCancel&) {
  if (hand_eye_.phase == HandEyeCapture::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "the hand-eye step is not running");
  if (hand_eye_.phase == HandEyeCapture::Phase::kSolving) {
    tasks_.Cancel(hand_eye_.task_id);
    return Status::Ok();
  }
  hand_eye_ = HandEyeCapture{};
  state_.calibration_handeye.phase = "cancelled";
  state_.calibration_handeye.error = "cancelled by the operator";
  state_.Notify(Severity::kWarning, "hand-eye: cancelled (no further moves)");
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibHandEyeSave& a) {
  if (!state_.calibration_handeye.result) return MakeError(ErrorCode::kFailedPrecondition, "nothing to save: run the hand-eye step first");
  ANTHESIS_RETURN_IF_ERROR(SaveResultFile(a.path, state_.calibration_handeye.ResultJson().dump(2) + "\n"));
  state_.calibration_handeye.saved.push_back(a.path);
  state_.Notify(Severity::kInfo, "hand-eye saved to " + a.path, true);
  return Status::Ok();
}

void Controller::FailHandEye(const std::string& why) {
  hand_eye_ = HandEyeCapture{};
  state_.calibration_handeye.phase = "failed";
  state_.calibration_handeye.error = why;
  state_.Notify(Severity::kError, "hand-eye: " + why);
}

void Controller::UpdateHandEye() {
  HandEyeCapture& capture = hand_eye_;
  HandEyeView& view = state_.calibration_handeye;
  if (capture.phase == HandEyeCapture::Phase::kIdle) return;
  if (capture.phase == HandEyeCapture::Phase::kPlanning || capture.phase == HandEyeCapture::Phase::kSolving) {
    if (!tasks_.IsRunning(capture.task_id) && capture.phase == HandEyeCapture::Phase::kSolving) {
      const std::string why = state_.finished_tasks.empty() ? "" : state_.finished_tasks.back().error;
      hand_eye_ = HandEyeCapture{};
      view.phase = why.empty() || why == "cancelled" ? "cancelled" : "failed";
      view.error = why.empty() ? "cancelled" : why;
    }
    return;
  }
  if (state_.rig.stopped) return FailHandEye("stopped by STOP");
  if (capture.phase == HandEyeCapture::Phase::kStartView) {
    if (HandEyeFrameAtPose(capture.wait_after_us)) return StartHandEyePlanning();
    if (state_.clock_s - capture.phase_started_s > kFrameTimeoutS) return FailHandEye("no camera frame at the start pose in time");
    return;
  }
  const robot::ArmMount& mount = *state_.rig.profile->arm;
  const double waited = state_.clock_s - capture.phase_started_s;
  const size_t total = capture.poses.size();
  const robot::JointAngles& target = capture.poses[capture.next];
  view.fraction = 0.8 * (static_cast<double>(capture.next) + (capture.phase == HandEyeCapture::Phase::kSettling ? 0.5 : 0.0)) /
                  static_cast<double>(total);
  const std::string pose_text = "pose " + std::to_string(capture.next + 1) + " of " + std::to_string(total);

  if (capture.phase == HandEyeCapture::Phase::kMoving) {
    if (!capture.move) {
      auto client = ConnectedClient(mount.controller);
      if (!client.ok()) return FailHandEye(client.error().message);
      capture.move = (*client)->Send(capture.lines[capture.next]);
      view.stage = pose_text + ": moving";
    }
    if (capture.move->wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      const robot::CommandResult& result = capture.move->get();
      if (!result.ok) return FailHandEye("the move to " + pose_text + " failed: " + result.Describe());
      // The line's ok comes when it is queued: arrived once Idle at the planned joints.
      const ControllerView* arm_view = state_.rig.Find(mount.controller);
      bool arrived = arm_view != nullptr && arm_view->state == "Idle";
      for (size_t i = 0; i < 6 && arrived; ++i) arrived = std::abs(state_.rig.arm_joints_deg[i] - target[i] * 180.0 / M_PI) < kArrivedDeg;
      if (arrived) {
        capture.phase = HandEyeCapture::Phase::kSettling;
        capture.phase_started_s = state_.clock_s;
        capture.wait_after_us = robot::NowUs() + kSettleUs;
        view.phase = "settling";
        view.stage = pose_text + ": taking the view";
      }
    }
    if (waited > kMoveTimeoutS) return FailHandEye("the move to " + pose_text + " did not finish in time");
    return;
  }

  // Settling: the first frame newer than the settle time (simulated: rendered at the pose).
  const auto& latest = state_.camera.latest;
  if (!HandEyeFrameAtPose(capture.wait_after_us)) {
    if (waited > kFrameTimeoutS) return FailHandEye("no camera frame at " + pose_text + " in time");
    return;
  }
  if (const std::string size = FrameSizeMismatch(latest->frame.image, capture.model); !size.empty()) {
    return FailHandEye(size);
  }
  capture.images.push_back(latest->frame.image);
  capture.reached.push_back(CurrentArmJoints());  // the controller's reported joints, as on a real arm
  view.visited = static_cast<int>(capture.images.size());
  view.last_view_bgr = latest->frame.image;
  view.revision++;
  capture.next++;
  capture.move.reset();
  if (capture.next < total) {
    capture.phase = HandEyeCapture::Phase::kMoving;
    capture.phase_started_s = state_.clock_s;
    view.phase = "moving";
    return;
  }
  StartHandEyeSolve();
}

void Controller::StartHandEyeSolve() {
  HandEyeCapture& capture = hand_eye_;
  HandEyeView& view = state_.calibration_handeye;
  const robot::RigProfile& profile = *state_.rig.profile;
  const robot::ArmMount& mount = *profile.arm;
  // Back to the start pose while the worker solves (a pose checked with the others).
  if (auto client = ConnectedClient(mount.controller); client.ok()) {
    services_.machine.Track(mount.controller, "back to the start of the hand-eye step", (*client)->Send(capture.back_line));
  }
  capture.phase = HandEyeCapture::Phase::kSolving;
  view.phase = "solving";
  view.fraction = 0.8;
  view.stage = "board detection and solve";
  const std::vector<cv::Mat> images = capture.images;
  const std::vector<robot::JointAngles> reached = capture.reached;
  const calibration::CameraModel model = capture.model;
  const calibration::ChessboardSpec board = capture.board;
  const Rigid3 carriage_from_base = mount.carriage_from_base;
  const Rigid3 gantry_from_carriage = GantryFromCarriage(capture.gantry);
  const bool fixed_camera = view.mount_key == "gantry_from_camera";
  const robot::ArmProfile arm_profile = mount.arm;
  capture.task_id = tasks_.Start(kSolveTask, [this, images, reached, model, board, carriage_from_base, gantry_from_carriage, fixed_camera,
                                              arm_profile](const Progress& progress) -> Expected<StateUpdate> {
    auto arm = robot::ArmKinematics::Create(arm_profile);
    if (!arm.ok()) return arm.error();
    std::vector<HandEyeCaptureView> views(images.size());
    std::vector<calibration::HandEyeObservation> observations;
    std::vector<size_t> used;
    cv::Mat last;
    for (size_t i = 0; i < images.size(); ++i) {
      if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
      progress.Report(0.6 * static_cast<double>(i) / static_cast<double>(images.size()), "board in view " + std::to_string(i + 1));
      views[i].joints_deg = Degrees(reached[i]);
      auto found = calibration::DetectChessboard(images[i], board);
      if (!found.ok()) return found.error();
      if (!found->found) {
        views[i].note = "no complete board found";
        continue;
      }
      views[i].board_found = true;
      calibration::HandEyeObservation observation;
      observation.base_from_gripper = arm->FlangePose(reached[i]);
      observation.view = calibration::BoardObservation::FromCorners("pose " + std::to_string(i + 1), images[i].size(), found->corners, board);
      observations.push_back(std::move(observation));
      used.push_back(i);
      last = images[i].clone();
      cv::drawChessboardCorners(last, board.PatternSize(), found->corners, true);
    }
    if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
    progress.Report(0.7, "hand-eye solve");
    calibration::HandEyeOptions options;
    options.setup = calibration::HandEyeSetup::kEyeToHand;
    auto solved = calibration::CalibrateHandEye(model, observations, options);
    if (!solved.ok()) return solved.error();
    for (size_t k = 0; k < used.size() && k < solved->view_rms_px.size(); ++k) views[used[k]].rms_px = solved->view_rms_px[k];
    auto result = std::make_shared<calibration::HandEyeCalibration>(std::move(solved).value());
    // The camera's mounting for the rig profile: base_from_camera carried to the carriage (or
    // to the frame, for a fixed camera, at the gantry position of the step).
    const Rigid3 carriage_from_camera = carriage_from_base * result->camera_mount;
    const Rigid3 mount_from_camera = fixed_camera ? gantry_from_carriage * carriage_from_camera : carriage_from_camera;
    return StateUpdate([this, views, last, result, mount_from_camera](AppState& state) {
      hand_eye_ = HandEyeCapture{};
      HandEyeView& v = state.calibration_handeye;
      v.phase = "done";
      v.fraction = 1.0;
      v.stage.clear();
      v.views = views;
      if (!last.empty()) v.last_view_bgr = last;
      v.result = *result;
      v.mount_from_camera = mount_from_camera;
      v.revision++;
      char text[200];
      std::snprintf(text, sizeof(text), "hand-eye: RMS %.3f px over %zu views (cv::calibrateHandEye %s: %.3f px)", result->rms_px,
                    result->view_rms_px.size(), result->opencv_method.c_str(), result->opencv_rms_px);
      state.Notify(Severity::kInfo, text, true);
    });
  });
}

}  // namespace anthesis::gui
