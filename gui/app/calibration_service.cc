#include "gui/app/calibration_service.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/report_image.h"
#include "gui/app/thread_priority.h"

namespace anthesis::gui {

CalibrationService::~CalibrationService() { Stop(); }

Status CalibrationService::Start(const calibration::SessionOptions& options) {
  auto session = calibration::CalibrationSession::Create(options);
  if (!session.ok()) return session.error();
  Stop();
  session_ = std::move(session).value();
  {
    std::lock_guard lock(mutex_);
    stop_ = false;
    pending_.reset();
    auto empty = std::make_shared<CalibrationSnapshot>();
    empty->coverage = session_->Coverage();
    latest_ = empty;
  }
  worker_ = std::thread([this] {
    LowerThisThreadPriority();
    Run();
  });
  return Status::Ok();
}

void CalibrationService::Stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
  session_.reset();  // cancels and joins a running solve
  std::lock_guard lock(mutex_);
  latest_.reset();
  pending_.reset();
}

void CalibrationService::Submit(std::shared_ptr<const CameraSnapshot> frame) {
  {
    std::lock_guard lock(mutex_);
    pending_ = std::move(frame);
  }
  wake_.notify_one();
}

void CalibrationService::RefreshViews() {
  {
    std::lock_guard lock(mutex_);
    refresh_ = true;
  }
  wake_.notify_one();
}

std::shared_ptr<const CalibrationSnapshot> CalibrationService::Latest() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

void CalibrationService::Run() {
  const cv::Size pattern = session_->options().board.PatternSize();
  for (;;) {
    std::shared_ptr<const CameraSnapshot> frame;
    bool refresh = false;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || pending_ || refresh_; });
      if (stop_) return;
      frame = std::move(pending_);
      pending_.reset();
      refresh = refresh_;
      refresh_ = false;
    }
    auto next = std::make_shared<CalibrationSnapshot>();
    {
      std::lock_guard lock(mutex_);
      if (latest_) *next = *latest_;
    }
    if (frame && !frame->frame.image.empty()) {
      next->feedback = session_->ProcessFrame(frame->frame.image, static_cast<double>(frame->frame.timestamp_us) * 1e-6);
      next->frame_sequence = frame->sequence;
      next->frames_processed++;
      cv::Mat preview = frame->frame.image.clone();
      if (!next->feedback.corners.empty()) {
        cv::drawChessboardCorners(preview, pattern, next->feedback.corners, next->feedback.board_found);
      }
      next->preview_bgr = preview;
    } else if (!refresh) {
      continue;
    }
    next->coverage = session_->Coverage();
    if (!next->coverage.heat_map.empty() && cv::countNonZero(next->coverage.heat_map) > 0) {
      next->heat_bgr = calibration::ColourMap(next->coverage.heat_map,
                                              cv::Size(16 * next->coverage.heat_map.cols, 16 * next->coverage.heat_map.rows));
    }
    next->views = session_->Views();
    std::lock_guard lock(mutex_);
    latest_ = std::move(next);
  }
}

}  // namespace anthesis::gui
