#include "gui/app/camera_service.h"

#include "gui/app/thread_priority.h"

#include <chrono>

#include "calibration/base/timing.h"

namespace anthesis::gui {

namespace {

constexpr size_t kFpsWindow = 30;

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Frames per second over a window of event times; the newest time is pushed first.
double PushAndRate(std::vector<double>& times, double now) {
  times.push_back(now);
  if (times.size() > kFpsWindow) times.erase(times.begin());
  if (times.size() < 2) return 0.0;
  const double span = times.back() - times.front();
  return span > 0.0 ? static_cast<double>(times.size() - 1) / span : 0.0;
}

}  // namespace

bool CameraOptions::SameDetection(const CameraOptions& o) const {
  return detection == o.detection && species == o.species;
}

bool CameraOptions::SameOverlay(const CameraOptions& o) const {
  const auto& a = overlay;
  const auto& b = o.overlay;
  return a.mask_tint == b.mask_tint && a.stamen_tint == b.stamen_tint && a.contours == b.contours &&
         a.ellipses == b.ellipses && a.pistils == b.pistils && a.arrows == b.arrows &&
         a.stamen_centroids == b.stamen_centroids && a.labels == b.labels && a.thickness_px == b.thickness_px;
}

CameraService::CameraService() { options_.overlay.labels = false; }

CameraService::~CameraService() { Close(); }

void CameraService::Open(std::unique_ptr<robot::CameraSource> source) {
  Close();
  std::lock_guard lock(mutex_);
  source_ = std::move(source);
  running_ = true;
  pending_frame_.reset();
  steps_requested_ = 0;
  capture_times_s_.clear();
  detect_times_s_.clear();
  stats_ = CameraStats{};
  stats_.open = true;
  stats_.paused = paused_;
  stats_.description = source_->Describe();
  capture_thread_ = std::thread([this] {
    LowerThisThreadPriority();
    CaptureLoop();
  });
  detect_thread_ = std::thread([this] {
    LowerThisThreadPriority();
    DetectLoop();
  });
}

void CameraService::Close() {
  {
    std::lock_guard lock(mutex_);
    if (!running_ && !capture_thread_.joinable()) return;
    running_ = false;
  }
  capture_wake_.notify_all();
  detect_wake_.notify_all();
  if (capture_thread_.joinable()) capture_thread_.join();
  if (detect_thread_.joinable()) detect_thread_.join();
  std::lock_guard lock(mutex_);
  source_.reset();
  stats_.open = false;
}

void CameraService::SetOptions(const CameraOptions& options) {
  {
    std::lock_guard lock(mutex_);
    options_ = options;
    options_.overlay.labels = false;
    ++options_revision_;
  }
  detect_wake_.notify_all();
}

void CameraService::SetPaused(bool paused) {
  {
    std::lock_guard lock(mutex_);
    paused_ = paused;
    stats_.paused = paused;
    // Frozen means the frame on screen stays: a frame captured before the freeze and not yet
    // shown is dropped (the detector also drops one it was working on, see DetectLoop).
    if (paused && pending_frame_ && !pending_is_step_) pending_frame_.reset();
  }
  capture_wake_.notify_all();
}

void CameraService::Step() {
  {
    std::lock_guard lock(mutex_);
    ++steps_requested_;
  }
  capture_wake_.notify_all();
}

std::shared_ptr<const CameraSnapshot> CameraService::Latest() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

CameraStats CameraService::Stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void CameraService::CaptureLoop() {
  // Sources pace themselves; each wait is bounded so that Close() is never kept waiting long.
  constexpr std::chrono::milliseconds kWait(200);
  constexpr int kStalledAfter = 5;  // consecutive timeouts before the camera counts as stalled
  int consecutive_timeouts = 0;
  while (true) {
    robot::CameraSource* source = nullptr;
    bool step = false;  // this capture is a Step() of the frozen camera
    {
      std::unique_lock lock(mutex_);
      capture_wake_.wait(lock, [this] { return !running_ || !paused_ || steps_requested_ > 0; });
      if (!running_) return;
      if (paused_) {
        --steps_requested_;
        step = true;
      }
      source = source_.get();
    }
    Expected<robot::Frame> frame = source->Next(kWait);
    std::lock_guard lock(mutex_);
    if (!running_) return;
    if (!frame.ok()) {
      const ErrorCode code = frame.error().code;
      if (code == ErrorCode::kTimeout) {
        ++stats_.timeouts;
        stats_.stalled = ++consecutive_timeouts >= kStalledAfter;
        if (step) ++steps_requested_;  // a step that got no frame is retried
        continue;
      }
      if (code == ErrorCode::kParseError) {
        ++stats_.unreadable;  // the source moves on to its next file
        continue;
      }
      // The end of a video or folder, or a device that went away: the capture ends, the last
      // frame stays on screen.
      stats_.error = frame.error().message;
      stats_.open = false;
      running_ = false;
      detect_wake_.notify_all();
      return;
    }
    consecutive_timeouts = 0;
    stats_.stalled = false;
    if (paused_ && !step) continue;  // the camera was frozen while this frame was on its way
    if (pending_frame_) ++stats_.frames_dropped;
    pending_frame_ = std::move(frame).value();
    pending_is_step_ = step;
    ++stats_.frames_captured;
    stats_.capture_fps = PushAndRate(capture_times_s_, NowSeconds());
    detect_wake_.notify_all();
  }
}

void CameraService::DetectLoop() {
  std::optional<robot::Frame> frame;
  std::shared_ptr<const vision::DetectionResult> detections;
  std::string detection_error;
  CameraOptions used;
  bool have_result = false;
  bool frame_is_step = false;
  uint64_t seen_revision = ~0ull;
  double detect_ms = 0.0;  // of the last detection actually run
  while (true) {
    CameraOptions options;
    bool new_frame = false;
    {
      std::unique_lock lock(mutex_);
      detect_wake_.wait(lock, [&] {
        return !running_ || pending_frame_.has_value() || (frame && options_revision_ != seen_revision);
      });
      if (!running_ && !pending_frame_) return;
      if (pending_frame_) {
        frame = std::move(*pending_frame_);
        frame_is_step = pending_is_step_;
        pending_frame_.reset();
        new_frame = true;
      }
      seen_revision = options_revision_;
      options = options_;
    }
    if (!frame) continue;
    Stopwatch detect_clock;
    if (new_frame || !have_result || !options.SameDetection(used)) {
      detect_clock.Restart();
      detections.reset();
      detection_error.clear();
      if (options.detection) {
        vision::DetectorOptions detector;
        detector.species = options.species;
        auto result = vision::DetectFlowers(frame->image, detector);
        if (result.ok()) {
          detections = std::make_shared<const vision::DetectionResult>(std::move(result).value());
        } else {
          detection_error = result.error().message;
        }
      }
      detect_ms = detect_clock.ElapsedMs();
    } else if (options.SameOverlay(used)) {
      continue;  // nothing changed for this frame
    }
    Stopwatch overlay_clock;
    auto snapshot = std::make_shared<CameraSnapshot>();
    snapshot->frame = *frame;
    snapshot->detections = detections;
    snapshot->detection_error = detection_error;
    snapshot->detect_ms = detect_ms;
    if (detections) {
      auto drawn = vision::RenderOverlay(frame->image, *detections, options.overlay);
      snapshot->overlay_bgr = drawn.ok() ? std::move(drawn).value() : frame->image;
    } else {
      snapshot->overlay_bgr = frame->image;
    }
    snapshot->overlay_ms = overlay_clock.ElapsedMs();
    snapshot->drawn_with = options;
    used = options;
    have_result = true;
    std::lock_guard lock(mutex_);
    if (new_frame && paused_ && !frame_is_step) {
      // Frozen while this frame was being detected: keep the frame that was on screen at the
      // freeze, and look at the options again for it.
      if (latest_) {
        frame = latest_->frame;
        detections = latest_->detections;
        detection_error = latest_->detection_error;
        detect_ms = latest_->detect_ms;
        used = latest_->drawn_with;
      } else {
        frame.reset();
        have_result = false;
      }
      seen_revision = ~0ull;
      continue;
    }
    snapshot->sequence = next_sequence_++;
    latest_ = std::move(snapshot);
    ++stats_.frames_processed;
    if (new_frame) stats_.detect_fps = PushAndRate(detect_times_s_, NowSeconds());
  }
}

}  // namespace anthesis::gui
