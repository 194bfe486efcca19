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
  rectifier_.reset();
  last_frame_.reset();
  maps_for_.reset();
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

void CalibrationService::SetRectifier(std::shared_ptr<const StereoRectifier> rectifier) {
  {
    std::lock_guard lock(mutex_);
    rectifier_ = std::move(rectifier);
    refresh_ = true;
  }
  wake_.notify_one();
}

bool CalibrationService::SplitStereo(const cv::Mat& image, cv::Mat& left, cv::Mat& right, std::string& message) {
  if (image.cols < 2 || image.cols % 2 != 0) {
    message = "a stereo session needs side-by-side frames (left | right) of even width, got " +
              std::to_string(image.cols) + " px";
    return false;
  }
  const int half = image.cols / 2;
  left = image(cv::Rect(0, 0, half, image.rows));
  right = image(cv::Rect(half, 0, half, image.rows));
  return true;
}

void CalibrationService::Rectify(const cv::Mat& left, const cv::Mat& right, CalibrationSnapshot& next) {
  std::shared_ptr<const StereoRectifier> rectifier;
  {
    std::lock_guard lock(mutex_);
    rectifier = rectifier_;
  }
  if (!rectifier) {
    next.rectified_bgr.release();
    return;
  }
  if (maps_for_ != rectifier) {
    auto maps = calibration::ComputeRectificationMaps(rectifier->left, rectifier->right, rectifier->rectification);
    if (!maps.ok()) {
      next.feedback.message = "rectification: " + maps.error().message;
      return;
    }
    maps_ = std::move(maps).value();
    maps_for_ = rectifier;
  }
  if (left.size() != maps_.left_x.size() || right.size() != maps_.right_x.size()) {
    next.rectified_bgr.release();
    return;
  }
  cv::Mat rect_left, rect_right, both;
  cv::remap(left, rect_left, maps_.left_x, maps_.left_y, cv::INTER_LINEAR);
  cv::remap(right, rect_right, maps_.right_x, maps_.right_y, cv::INTER_LINEAR);
  cv::hconcat(rect_left, rect_right, both);
  // Guide lines: a corresponding point lies on the same row in both halves.
  for (int y = 20; y < both.rows; y += 40) cv::line(both, {0, y}, {both.cols - 1, y}, cv::Scalar(0, 230, 0), 2);
  next.rectified_bgr = both;
  next.live_epipolar_rms_px = std::nan("");
  next.live_epipolar_max_px = std::nan("");
  const auto& fb = next.feedback;
  if (fb.left_found && fb.right_found && fb.corners.size() == fb.right_corners.size() && !fb.corners.empty()) {
    const auto& r = rectifier->rectification;
    double sum = 0.0, worst = 0.0;
    for (size_t i = 0; i < fb.corners.size(); ++i) {
      const Eigen::Vector2d a = calibration::RectifyPixel(rectifier->left, r.r1, r.p1, {fb.corners[i].x, fb.corners[i].y});
      const Eigen::Vector2d b =
          calibration::RectifyPixel(rectifier->right, r.r2, r.p2, {fb.right_corners[i].x, fb.right_corners[i].y});
      const double dy = std::abs(a.y() - b.y());
      sum += dy * dy;
      worst = std::max(worst, dy);
    }
    next.live_epipolar_rms_px = std::sqrt(sum / static_cast<double>(fb.corners.size()));
    next.live_epipolar_max_px = worst;
  }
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
    const bool stereo = session_->options().stereo;
    if (frame && !frame->frame.image.empty()) {
      last_frame_ = frame;
      const double time_s = static_cast<double>(frame->frame.timestamp_us) * 1e-6;
      cv::Mat preview = frame->frame.image.clone();
      if (stereo) {
        cv::Mat left, right;
        std::string message;
        if (SplitStereo(frame->frame.image, left, right, message)) {
          next->feedback = session_->ProcessStereoFrame(left, right, time_s);
          cv::Mat preview_left = preview(cv::Rect(0, 0, left.cols, left.rows));
          cv::Mat preview_right = preview(cv::Rect(left.cols, 0, right.cols, right.rows));
          const auto& fb = next->feedback;
          if (!fb.corners.empty()) cv::drawChessboardCorners(preview_left, pattern, fb.corners, fb.left_found);
          if (!fb.right_corners.empty()) cv::drawChessboardCorners(preview_right, pattern, fb.right_corners, fb.right_found);
          Rectify(left, right, *next);
          next->rectified_sequence = frame->sequence;
        } else {
          next->feedback = calibration::FrameFeedback{};
          next->feedback.message = message;
        }
      } else {
        next->feedback = session_->ProcessFrame(frame->frame.image, time_s);
        if (!next->feedback.corners.empty()) {
          cv::drawChessboardCorners(preview, pattern, next->feedback.corners, next->feedback.board_found);
        }
      }
      next->frame_sequence = frame->sequence;
      next->frames_processed++;
      next->preview_bgr = preview;
    } else if (!refresh) {
      continue;
    } else if (stereo && last_frame_) {
      // A new rectifier: rectify the last frame at once rather than at the next one.
      cv::Mat left, right;
      std::string message;
      if (SplitStereo(last_frame_->frame.image, left, right, message)) {
        Rectify(left, right, *next);
        next->rectified_sequence = last_frame_->sequence;
      }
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
