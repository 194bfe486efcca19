// The calibration wizard's worker: a calibration::CalibrationSession fed with the newest camera
// frame on its own thread (board detection costs ~20 ms a frame, never on the UI thread), and a
// snapshot of what the wizard shows (live corners drawn on the frame, decision, coverage, views)
// that the UI thread picks up once a frame. Captures, removals and the solve go straight to the
// session, whose methods are safe to call while the worker processes a frame.
// A stereo session takes side-by-side frames (left | right, as the "stereoboard" source and
// side-by-side USB stereo cameras deliver them); once solved, the worker also rectifies every
// frame (the rectification preview) and measures the live corners' epipolar error.
#pragma once

#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/calibration_session.h"
#include "calibration/stereo_calibration.h"
#include "gui/app/camera_service.h"

namespace anthesis::gui {

struct CalibrationSnapshot {
  int64_t frames_processed = 0;
  int64_t frame_sequence = -1;            // camera snapshot the feedback is for
  calibration::FrameFeedback feedback;    // of the newest processed frame
  cv::Mat preview_bgr;                    // that frame with the live corners (or nothing) drawn
  calibration::CoverageSummary coverage;  // of the views held
  cv::Mat heat_bgr;                       // the coverage heat map in colour
  std::vector<calibration::CapturedView> views;  // capture order (thumbnails included)

  // Stereo sessions, once a solve's rectification is set: the newest frame rectified (left |
  // right, with horizontal guide lines) and |y_left - y_right| of its rectified live corners.
  cv::Mat rectified_bgr;
  int64_t rectified_sequence = -1;  // camera snapshot the rectified view is of
  double live_epipolar_rms_px = std::nan("");
  double live_epipolar_max_px = std::nan("");
};

// The two cameras of a solved stereo pair and their rectification.
struct StereoRectifier {
  calibration::CameraModel left;
  calibration::CameraModel right;
  calibration::Rectification rectification;
};

class CalibrationService {
 public:
  CalibrationService() = default;
  ~CalibrationService();
  CalibrationService(const CalibrationService&) = delete;
  CalibrationService& operator=(const CalibrationService&) = delete;

  // Starts a new session (stopping the previous one and dropping its views).
  Status Start(const calibration::SessionOptions& options);
  void Stop();
  bool active() const { return session_ != nullptr; }

  // The newest camera frame; an older one not yet taken is replaced, never queued.
  void Submit(std::shared_ptr<const CameraSnapshot> frame);
  // After a capture or removal: refresh the snapshot's views and coverage without a new frame.
  void RefreshViews();
  std::shared_ptr<const CalibrationSnapshot> Latest() const;
  // Stereo: rectify from now on with `rectifier` (its maps are built on the worker); null stops.
  void SetRectifier(std::shared_ptr<const StereoRectifier> rectifier);

  calibration::CalibrationSession* session() { return session_.get(); }

 private:
  void Run();
  // Side-by-side frame -> the two halves; false (and a message) when it cannot be split.
  static bool SplitStereo(const cv::Mat& image, cv::Mat& left, cv::Mat& right, std::string& message);
  void Rectify(const cv::Mat& left, const cv::Mat& right, CalibrationSnapshot& next);

  std::unique_ptr<calibration::CalibrationSession> session_;
  std::thread worker_;
  mutable std::mutex mutex_;  // guards the fields below
  std::condition_variable wake_;
  bool stop_ = false;
  bool refresh_ = false;
  std::shared_ptr<const CameraSnapshot> pending_;
  std::shared_ptr<const CalibrationSnapshot> latest_;
  std::shared_ptr<const StereoRectifier> rectifier_;  // guarded by mutex_
  std::shared_ptr<const CameraSnapshot> last_frame_;   // worker only: re-rectified on a new rectifier

  // Worker only: maps of the rectifier they were built for.
  std::shared_ptr<const StereoRectifier> maps_for_;
  calibration::RectificationMaps maps_;
};

}  // namespace anthesis::gui
