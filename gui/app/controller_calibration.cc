// The Controller's calibration wizard: a session on the Camera panel's frames (the board
// detection runs on the calibration service's worker), captures and removals, the solve with
// its report on the session's worker, and saving the camera as OpenCV or ROS YAML.
#include <filesystem>

#include "calibration/camera_file.h"
#include "gui/app/controller.h"
#include "gui/app/frame_sources.h"

namespace anthesis::gui {

namespace {

const char* SolveStateName(calibration::SolveStatus::State state) {
  switch (state) {
    case calibration::SolveStatus::State::kIdle: return "idle";
    case calibration::SolveStatus::State::kRunning: return "running";
    case calibration::SolveStatus::State::kDone: return "done";
    case calibration::SolveStatus::State::kFailed: return "failed";
    case calibration::SolveStatus::State::kCancelled: return "cancelled";
  }
  return "idle";
}

}  // namespace

Status Controller::RequireCalibration() const {
  if (!services_.calibration.active()) {
    return MakeError(ErrorCode::kFailedPrecondition, "no calibration session: start one first");
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibStart& a) {
  const std::string board_text = a.board.empty() ? state_.settings.calib_board : a.board;
  const double square = a.square_mm > 0.0 ? a.square_mm : state_.settings.calib_square_mm;
  const std::string model_text = a.model.empty() ? state_.settings.calib_model : a.model;
  auto board = calibration::ParseChessboardSpec(board_text, square);
  if (!board.ok()) return board.error();
  auto lens = calibration::ParseLensModel(model_text);
  if (!lens.ok()) return lens.error();
  if (services_.calibration.active() && state_.calibration.solve_state == "running") {
    return MakeError(ErrorCode::kFailedPrecondition, "a solve is running: cancel it first");
  }
  calibration::SessionOptions options;
  options.board = *board;
  options.stereo = a.stereo;
  options.auto_capture.enabled = state_.settings.calib_auto_capture;
  ANTHESIS_RETURN_IF_ERROR(services_.calibration.Start(options));
  state_.settings.calib_board = board_text;
  state_.settings.calib_square_mm = square;
  state_.settings.calib_model = model_text;
  CalibrationView view;
  view.active = true;
  view.board = board_text;
  view.square_mm = square;
  view.model = model_text;
  view.stereo = a.stereo;
  view.auto_capture = options.auto_capture.enabled;
  state_.calibration = std::move(view);
  calib_submitted_sequence_ = -1;
  calib_reported_capture_ = -1;
  if (!state_.camera.stats.open) state_.Notify(Severity::kWarning, "calibration: open a camera to see the board");
  if (a.stereo && state_.camera.stats.open && !IsStereoBoardSpec(state_.camera.source)) {
    state_.Notify(Severity::kWarning, "stereo calibration: the camera must deliver side-by-side frames (left | right)");
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibStop&) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  services_.calibration.Stop();
  state_.calibration = CalibrationView{};
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibCapture&) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  auto id = services_.calibration.session()->CaptureLastFrame();
  if (!id.ok()) return id.error();
  services_.calibration.RefreshViews();
  state_.Notify(Severity::kInfo, "calibration: captured view " + std::to_string(*id), false);
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibAutoCapture& a) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  services_.calibration.session()->SetAutoCapture(a.enabled);
  state_.calibration.auto_capture = a.enabled;
  state_.settings.calib_auto_capture = a.enabled;
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibRemoveView& a) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  ANTHESIS_RETURN_IF_ERROR(services_.calibration.session()->RemoveView(a.id));
  services_.calibration.RefreshViews();
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibClearViews&) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  services_.calibration.session()->ClearViews();
  services_.calibration.RefreshViews();
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibSolve&) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  auto lens = calibration::ParseLensModel(state_.calibration.model);
  if (!lens.ok()) return lens.error();
  calibration::CalibrationJobOptions job;
  job.solve.lens = *lens;
  job.working_distance = state_.settings.calib_working_distance_mm;
  ANTHESIS_RETURN_IF_ERROR(services_.calibration.session()->StartSolve(job));
  state_.calibration.solve_state = "running";
  state_.calibration.solve_fraction = 0.0;
  state_.calibration.solve_error.clear();
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibCancel&) {
  ANTHESIS_RETURN_IF_ERROR(RequireCalibration());
  if (state_.calibration.solve_state != "running") return MakeError(ErrorCode::kFailedPrecondition, "no solve is running");
  services_.calibration.session()->CancelSolve();
  return Status::Ok();
}

Status Controller::Handle(const actions::CalibSave& a) {
  if (!state_.calibration.report) return MakeError(ErrorCode::kFailedPrecondition, "nothing to save: solve first");
  auto format = calibration::ParseCalibrationFileFormat(a.format);
  if (!format.ok()) return format.error();
  if (a.path.empty()) return MakeError(ErrorCode::kInvalidArgument, "give a file to write");
  const calibration::CalibrationFile file = calibration::MakeCalibrationFile(*state_.calibration.report);
  std::vector<std::string> written;
  if (*format == calibration::CalibrationFileFormat::kOpenCv) {
    ANTHESIS_RETURN_IF_ERROR(calibration::SaveOpenCvFile(a.path, file));
    written.push_back(a.path);
  } else {
    auto files = calibration::SaveRosFiles(a.path, file);
    if (!files.ok()) return files.error();
    for (const auto& f : *files) written.push_back(f.string());
  }
  for (const auto& f : written) {
    state_.calibration.saved.push_back(f);
    state_.Notify(Severity::kInfo, "calibration saved to " + f, true);
  }
  return Status::Ok();
}

void Controller::UpdateCalibration() {
  if (!services_.calibration.active()) return;
  CalibrationView& view = state_.calibration;
  // The newest camera frame goes to the worker (it keeps only the newest).
  if (state_.camera.latest && state_.camera.latest->sequence != calib_submitted_sequence_) {
    calib_submitted_sequence_ = state_.camera.latest->sequence;
    services_.calibration.Submit(state_.camera.latest);
  }
  view.snapshot = services_.calibration.Latest();
  if (view.snapshot && view.snapshot->feedback.captured_id > 0 &&
      view.snapshot->feedback.captured_id != calib_reported_capture_) {
    calib_reported_capture_ = view.snapshot->feedback.captured_id;
    state_.Notify(Severity::kInfo, "calibration: captured view " + std::to_string(calib_reported_capture_), false);
  }
  if (view.solve_state != "running") return;
  calibration::CalibrationSession* session = services_.calibration.session();
  const calibration::SolveStatus status = session->PollSolve();
  view.solve_fraction = status.fraction;
  view.solve_stage = status.stage;
  if (status.state == calibration::SolveStatus::State::kRunning) return;
  auto result = session->TakeSolveResult();
  if (!result) {
    view.solve_state = SolveStateName(status.state);
    return;
  }
  if (!result->ok()) {
    view.solve_state = status.state == calibration::SolveStatus::State::kCancelled ? "cancelled" : "failed";
    view.solve_error = result->error().message;
    state_.Notify(view.solve_state == "cancelled" ? Severity::kWarning : Severity::kError,
                  "calibration solve " + view.solve_state + ": " + view.solve_error);
    return;
  }
  view.solve_state = "done";
  view.solve_fraction = 1.0;
  AdoptReport(view, std::make_shared<const calibration::CalibrationReport>(std::move(*result).value()));
  if (view.report->stereo) {
    auto rectifier = std::make_shared<StereoRectifier>();
    rectifier->left = view.report->stereo->left;
    rectifier->right = view.report->stereo->right;
    rectifier->rectification = view.report->stereo->rectification;
    services_.calibration.SetRectifier(std::move(rectifier));
  }
  services_.calibration.RefreshViews();
  char text[200];
  if (const auto& st = view.report->stereo) {
    std::snprintf(text, sizeof(text), "stereo solved: baseline %.2f mm, RMS %.3f px over %d pairs, epipolar RMS %.3f px",
                  st->right_from_left.translation.norm(), st->rms_px, st->pairs_used, st->epipolar.rms_px);
    state_.Notify(Severity::kInfo, text, true);
    return;
  }
  const auto& left = view.report->left;
  std::snprintf(text, sizeof(text), "calibration solved: RMS %.3f px over %zu views, held-out %.3f px",
                left.calibration.rms_px, left.calibration.views.size(),
                left.cross_validation ? left.cross_validation->heldout_rms_px : std::nan(""));
  state_.Notify(Severity::kInfo, text, true);
}

}  // namespace anthesis::gui
