#include "calibration/calibration_session.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"

namespace anthesis::calibration {

const char* CaptureDecisionName(CaptureDecision decision) {
  switch (decision) {
    case CaptureDecision::kNoBoard: return "no_board";
    case CaptureDecision::kRejected: return "rejected";
    case CaptureDecision::kTooSimilar: return "too_similar";
    case CaptureDecision::kHolding: return "holding";
    case CaptureDecision::kCaptured: return "captured";
    case CaptureDecision::kManual: return "manual";
  }
  return "unknown";
}

Status AutoCaptureOptions::Validate() const {
  if (!(still_seconds >= 0) || !(still_px > 0) || !(cooldown_seconds >= 0)) {
    return MakeError(ErrorCode::kInvalidArgument, "auto-capture times and motion limit must be positive");
  }
  return Status::Ok();
}

Status SessionOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  ANTHESIS_RETURN_IF_ERROR(detection.Validate());
  ANTHESIS_RETURN_IF_ERROR(quality.Validate());
  ANTHESIS_RETURN_IF_ERROR(coverage.Validate());
  ANTHESIS_RETURN_IF_ERROR(auto_capture.Validate());
  if (thumbnail_width < 0 || thumbnail_width > 4096) {
    return MakeError(ErrorCode::kInvalidArgument, "thumbnail width must be 0..4096 pixels");
  }
  return Status::Ok();
}

Expected<std::unique_ptr<CalibrationSession>> CalibrationSession::Create(const SessionOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<CalibrationSession>(new CalibrationSession(options));
}

CalibrationSession::CalibrationSession(const SessionOptions& options) : options_(options) {}

CalibrationSession::~CalibrationSession() {
  cancel_ = true;
  JoinWorker();
}

void CalibrationSession::JoinWorker() {
  if (worker_.joinable()) worker_.join();
}

FrameFeedback CalibrationSession::ProcessFrame(const cv::Mat& image, double time_s) {
  if (options_.stereo) {
    FrameFeedback fb;
    fb.time_s = time_s;
    fb.message = "this is a stereo session: feed frame pairs";
    return fb;
  }
  return Process(image, nullptr, time_s);
}

FrameFeedback CalibrationSession::ProcessStereoFrame(const cv::Mat& left, const cv::Mat& right, double time_s) {
  if (!options_.stereo) {
    FrameFeedback fb;
    fb.time_s = time_s;
    fb.message = "this is a single-camera session: feed single frames";
    return fb;
  }
  return Process(left, &right, time_s);
}

namespace {

cv::Mat Thumbnail(const cv::Mat& image, int width) {
  if (width <= 0 || image.empty()) return {};
  cv::Mat out;
  const double scale = static_cast<double>(width) / image.cols;
  cv::resize(image, out, cv::Size(width, std::max(1, static_cast<int>(std::lround(image.rows * scale)))), 0, 0,
             cv::INTER_AREA);
  return out;
}

double MaxMotion(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  if (a.size() != b.size() || a.empty()) return std::numeric_limits<double>::infinity();
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, static_cast<double>(cv::norm(a[i] - b[i])));
  return worst;
}

}  // namespace

FrameFeedback CalibrationSession::Process(const cv::Mat& left, const cv::Mat* right, double time_s) {
  FrameFeedback fb;
  fb.time_s = time_s;
  fb.novelty = std::numeric_limits<double>::infinity();
  const Stopwatch timer;
  auto dl = DetectChessboard(left, options_.board, options_.detection);
  if (!dl.ok()) {
    fb.message = dl.error().message;
    return fb;
  }
  std::optional<ChessboardDetection> dr;
  if (right != nullptr) {
    auto d = DetectChessboard(*right, options_.board, options_.detection);
    if (!d.ok()) {
      fb.message = "right image: " + d.error().message;
      return fb;
    }
    if (d->image_size != dl->image_size) {
      fb.message = "the left and right images differ in size";
      return fb;
    }
    dr = std::move(d).value();
  }
  fb.detection_ms = timer.ElapsedMs();
  fb.left_found = dl->found;
  fb.corners = dl->corners;
  if (dr) {
    fb.right_found = dr->found;
    fb.right_corners = dr->corners;
  }

  std::lock_guard<std::mutex> lock(mutex_);
  if (image_size_ != dl->image_size) {
    if (!views_.empty()) {
      fb.message = "frame size changed to " + std::to_string(dl->image_size.width) + "x" +
                   std::to_string(dl->image_size.height) + " but the session's views are " +
                   std::to_string(image_size_.width) + "x" + std::to_string(image_size_.height) + ": clear the views first";
      return fb;
    }
    image_size_ = dl->image_size;
    coverage_ = std::make_unique<CoverageTracker>(image_size_, options_.coverage);
  }
  fb.board_found = dl->found && (!dr || dr->found);
  if (!fb.board_found) {
    previous_corners_.clear();
    still_since_s_ = -1.0;
    fb.decision = CaptureDecision::kNoBoard;
    if (dr && dl->found != dr->found) {
      fb.message = std::string("the whole board is only in the ") + (dl->found ? "left" : "right") + " image";
    } else {
      fb.message = "no complete board in view";
    }
    return fb;
  }

  auto quality = AssessView(*dl, options_.board, options_.quality, camera_ ? &*camera_ : nullptr);
  if (!quality.ok()) {
    fb.message = quality.error().message;
    return fb;
  }
  fb.quality = *quality;
  if (dr) {
    auto rq = AssessView(*dr, options_.board, options_.quality, nullptr);
    if (rq.ok()) fb.right_quality = *rq;
  }
  fb.metrics = ComputeViewMetrics(dl->corners, options_.board, image_size_, fb.quality);

  // Stillness: corner motion between consecutive frames, scaled to the image width.
  fb.motion_px = MaxMotion(fb.corners, previous_corners_);
  const double still_limit = options_.auto_capture.still_px * image_size_.width / 640.0;
  if (!(fb.motion_px <= still_limit) || still_since_s_ < 0) still_since_s_ = time_s;
  previous_corners_ = fb.corners;
  previous_time_s_ = time_s;
  fb.still_for_s = time_s - still_since_s_;

  if (!fb.quality.usable() || (dr && !fb.right_quality.usable())) {
    fb.decision = CaptureDecision::kRejected;
    fb.message = !fb.quality.usable() ? (dr ? "left: " : "") + fb.quality.Summary() : "right: " + fb.right_quality.Summary();
    return fb;
  }

  CapturedView candidate;
  candidate.time_s = time_s;
  candidate.view = BoardObservation::FromCorners("", image_size_, dl->corners, options_.board);
  if (dr) candidate.right = BoardObservation::FromCorners("", image_size_, dr->corners, options_.board);
  candidate.quality = fb.quality;
  candidate.metrics = fb.metrics;
  candidate.thumbnail = Thumbnail(left, options_.thumbnail_width);
  last_usable_ = candidate;

  fb.novelty = coverage_->DistanceToNearest(fb.metrics);
  if (!coverage_->IsNovel(fb.metrics)) {
    fb.decision = CaptureDecision::kTooSimilar;
    fb.message = "a view like this is already held: move or tilt the board";
    return fb;
  }
  if (!options_.auto_capture.enabled) {
    fb.decision = CaptureDecision::kManual;
    fb.message = "new pose: capture it";
    return fb;
  }
  if (fb.still_for_s < options_.auto_capture.still_seconds ||
      time_s - last_capture_s_ < options_.auto_capture.cooldown_seconds) {
    fb.decision = CaptureDecision::kHolding;
    fb.message = "new pose: hold still";
    return fb;
  }
  fb.captured_id = AddLocked(std::move(candidate));
  last_usable_.reset();
  last_capture_s_ = time_s;
  fb.decision = CaptureDecision::kCaptured;
  fb.message = "captured view " + std::to_string(fb.captured_id) + " (" + std::to_string(views_.size()) + " held)";
  return fb;
}

int CalibrationSession::AddLocked(CapturedView view) {
  view.id = next_id_++;
  const std::string name = "view " + std::to_string(view.id);
  if (view.view.name.empty()) view.view.name = name;
  if (view.right && view.right->name.empty()) view.right->name = name + " right";
  coverage_->Add(view.metrics, CornersCv(view.view));
  views_.push_back(std::move(view));
  return views_.back().id;
}

Expected<int> CalibrationSession::CaptureLastFrame() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!last_usable_) {
    return MakeError(ErrorCode::kFailedPrecondition, "no usable board in the recent frames to capture");
  }
  const int id = AddLocked(std::move(*last_usable_));
  last_usable_.reset();
  last_capture_s_ = previous_time_s_;
  return id;
}

Expected<int> CalibrationSession::AddView(const ChessboardDetection& detection, const std::string& name,
                                          const std::optional<ChessboardDetection>& right) {
  if (!detection.found) return MakeError(ErrorCode::kInvalidArgument, "view '" + name + "' has no board");
  if (options_.stereo != right.has_value()) {
    return MakeError(ErrorCode::kInvalidArgument, options_.stereo ? "a stereo session needs both images of a view"
                                                                  : "a single-camera session takes one image per view");
  }
  if (right && (!right->found || right->image_size != detection.image_size)) {
    return MakeError(ErrorCode::kInvalidArgument, "view '" + name + "': the right image has no board or another size");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (image_size_ != detection.image_size) {
    if (!views_.empty()) return MakeError(ErrorCode::kInvalidArgument, "view '" + name + "' differs in size from the views held");
    image_size_ = detection.image_size;
    coverage_ = std::make_unique<CoverageTracker>(image_size_, options_.coverage);
  }
  auto quality = AssessView(detection, options_.board, options_.quality, camera_ ? &*camera_ : nullptr);
  if (!quality.ok()) return quality.error();
  if (!quality->usable()) return MakeError(ErrorCode::kInvalidArgument, "view '" + name + "' rejected: " + quality->Summary());
  CapturedView view;
  view.view = BoardObservation::FromCorners(name, image_size_, detection.corners, options_.board);
  if (right) view.right = BoardObservation::FromCorners(name + " right", image_size_, right->corners, options_.board);
  view.quality = *quality;
  view.metrics = ComputeViewMetrics(detection.corners, options_.board, image_size_, *quality);
  return AddLocked(std::move(view));
}

Status CalibrationSession::RemoveView(int id) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = std::find_if(views_.begin(), views_.end(), [id](const CapturedView& v) { return v.id == id; });
  if (it == views_.end()) return MakeError(ErrorCode::kNotFound, "no view with id " + std::to_string(id));
  views_.erase(it);
  RebuildCoverageLocked();
  return Status::Ok();
}

void CalibrationSession::ClearViews() {
  std::lock_guard<std::mutex> lock(mutex_);
  views_.clear();
  last_usable_.reset();
  RebuildCoverageLocked();
}

void CalibrationSession::RebuildCoverageLocked() {
  if (!coverage_) return;
  coverage_->Clear();
  for (const CapturedView& v : views_) coverage_->Add(v.metrics, CornersCv(v.view));
}

void CalibrationSession::SetAutoCapture(bool enabled) {
  std::lock_guard<std::mutex> lock(mutex_);
  options_.auto_capture.enabled = enabled;
}

std::vector<CapturedView> CalibrationSession::Views() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return views_;
}

int CalibrationSession::ViewCount() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(views_.size());
}

CoverageSummary CalibrationSession::Coverage() const {
  std::lock_guard<std::mutex> lock(mutex_);
  CoverageSummary summary;
  summary.views = static_cast<int>(views_.size());
  if (!coverage_) {
    summary.heat_map = cv::Mat::zeros(options_.coverage.heat_rows, options_.coverage.heat_cols, CV_32F);
    summary.hint = CoverageTracker(cv::Size(640, 480), options_.coverage).NextPose();
    for (const char* name : {"X", "Y", "Size", "Skew"}) summary.bars.push_back({name, 0.0, 0.0, 0.0});
    return summary;
  }
  summary.bars = coverage_->Bars();
  summary.heat_map = coverage_->HeatMap().clone();
  summary.covered_fraction = coverage_->CoveredFraction();
  summary.hint = coverage_->NextPose();
  return summary;
}

Status CalibrationSession::StartSolve(const CalibrationJobOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  {
    std::lock_guard<std::mutex> lock(solve_mutex_);
    if (solve_status_.state == SolveStatus::State::kRunning) {
      return MakeError(ErrorCode::kFailedPrecondition, "a solve is already running");
    }
    if (solve_result_) return MakeError(ErrorCode::kFailedPrecondition, "take the previous solve's result first");
  }
  std::vector<BoardObservation> views;
  std::vector<StereoPair> pairs;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (views_.size() < 3) {
      return MakeError(ErrorCode::kFailedPrecondition,
                       "need at least 3 views to calibrate, have " + std::to_string(views_.size()));
    }
    for (const CapturedView& v : views_) {
      views.push_back(v.view);
      if (options_.stereo) pairs.push_back({v.view.name, v.view, v.right});
    }
  }
  JoinWorker();  // a finished worker whose result was taken
  cancel_ = false;
  {
    std::lock_guard<std::mutex> lock(solve_mutex_);
    solve_status_ = {SolveStatus::State::kRunning, 0.0, "starting"};
  }
  const bool stereo = options_.stereo;
  worker_ = std::thread([this, options, views = std::move(views), pairs = std::move(pairs), stereo] {
    const Progress progress(
        [this](double fraction, std::string_view stage) {
          std::lock_guard<std::mutex> lock(solve_mutex_);
          solve_status_.fraction = std::max(solve_status_.fraction, fraction);
          solve_status_.stage = std::string(stage);
        },
        &cancel_);
    Expected<CalibrationReport> result =
        stereo ? RunStereoCalibration(pairs, options, progress) : RunMonoCalibration(views, options, progress);
    std::lock_guard<std::mutex> lock(solve_mutex_);
    if (result.ok()) {
      solve_status_.state = SolveStatus::State::kDone;
      solve_status_.fraction = 1.0;
      solve_status_.stage = "done";
    } else if (result.error().code == ErrorCode::kCancelled) {
      solve_status_.state = SolveStatus::State::kCancelled;
      solve_status_.stage = "cancelled";
    } else {
      solve_status_.state = SolveStatus::State::kFailed;
      solve_status_.stage = result.error().message;
    }
    solve_result_ = std::move(result);
  });
  return Status::Ok();
}

SolveStatus CalibrationSession::PollSolve() const {
  std::lock_guard<std::mutex> lock(solve_mutex_);
  return solve_status_;
}

void CalibrationSession::CancelSolve() { cancel_ = true; }

std::optional<Expected<CalibrationReport>> CalibrationSession::TakeSolveResult() {
  std::optional<Expected<CalibrationReport>> result;
  {
    std::lock_guard<std::mutex> lock(solve_mutex_);
    if (!solve_result_) return std::nullopt;
    result = std::move(solve_result_);
    solve_result_.reset();
    solve_status_ = SolveStatus{};
  }
  JoinWorker();
  if (result->ok()) {
    const CalibrationReport& report = result->value();
    std::lock_guard<std::mutex> lock(mutex_);
    camera_ = report.stereo ? report.stereo->left : report.left.calibration.camera;
  }
  return result;
}

}  // namespace anthesis::calibration
