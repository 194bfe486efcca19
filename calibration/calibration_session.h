// The guided calibration session the GUI wizard drives: feed it camera frames, it answers with
// live corners, view quality, coverage (ROS-style bars, heat map), the next pose to show, and
// whether it captured the frame (auto-capture when a new pose is held still). The solve and
// its report run on a worker thread with progress and cancellation; the caller polls.
//
// Threading: ProcessFrame / views / coverage calls may come from one thread (the camera or UI
// thread); solve calls from any thread. Every public method is safe to call concurrently
// with a running solve, which works on a copy of the views.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/board_observation.h"
#include "calibration/calibration_job.h"
#include "calibration/chessboard.h"
#include "calibration/coverage.h"
#include "calibration/view_quality.h"

namespace anthesis::calibration {

struct AutoCaptureOptions {
  bool enabled = true;
  double still_seconds = 0.5;     // the board must be held still this long
  double still_px = 1.5;          // corner motion per frame below this is "still" (per 640 px of width)
  double cooldown_seconds = 0.8;  // after a capture, before the next one
  Status Validate() const;
};

struct SessionOptions {
  ChessboardSpec board;
  bool stereo = false;  // frames come in left/right pairs (ProcessStereoFrame)
  // Live detection: downscaled search only, so a frame costs ~20 ms at 640x480.
  DetectionOptions detection = [] {
    DetectionOptions d;
    d.full_resolution_retry = false;
    return d;
  }();
  ViewQualityOptions quality;
  CoverageOptions coverage;
  AutoCaptureOptions auto_capture;
  int thumbnail_width = 160;  // pixels; 0 keeps no thumbnails
  Status Validate() const;
};

enum class CaptureDecision {
  kNoBoard,     // no (complete) board in the frame
  kRejected,    // board found but the view would harm the solve (see quality.problems)
  kTooSimilar,  // a view like it is already held
  kHolding,     // new pose: hold it still a little longer
  kCaptured,    // added as a view
  kManual,      // auto-capture is off: CaptureLastFrame() would add it
};
const char* CaptureDecisionName(CaptureDecision decision);  // "no_board", "rejected", ...

struct FrameFeedback {
  double time_s = 0.0;
  bool board_found = false;          // all cameras of the frame found the board
  std::vector<cv::Point2f> corners;  // live corners (pixels) of the (left) camera, board order
  std::vector<cv::Point2f> right_corners;
  bool left_found = false;
  bool right_found = false;
  ViewQuality quality;               // of the (left) view, when found
  ViewQuality right_quality;
  ViewMetrics metrics;
  double novelty = 0.0;              // distance to the nearest held view (infinity when none)
  double motion_px = 0.0;            // largest corner motion since the previous frame
  double still_for_s = 0.0;          // how long the board has been held still
  CaptureDecision decision = CaptureDecision::kNoBoard;
  int captured_id = -1;              // id of the view when captured
  std::string message;               // one line for the operator
  double detection_ms = 0.0;
};

struct CapturedView {
  int id = 0;                       // unique within the session, increasing
  double time_s = 0.0;
  BoardObservation view;            // the (left) camera
  std::optional<BoardObservation> right;
  ViewQuality quality;
  ViewMetrics metrics;
  cv::Mat thumbnail;                // small copy of the (left) frame, same type as the frame
};

struct CoverageSummary {
  int views = 0;
  std::vector<CoverageBar> bars;  // X, Y, Size, Skew
  cv::Mat heat_map;               // corners seen per cell, CV_32F (a copy)
  double covered_fraction = 0.0;  // heat-map cells with a corner
  PoseHint hint;                  // what to show next
};

struct SolveStatus {
  enum class State { kIdle, kRunning, kDone, kFailed, kCancelled };
  State state = State::kIdle;
  double fraction = 0.0;  // 0..1 while running
  std::string stage;      // what the solve is doing
};

class CalibrationSession {
 public:
  static Expected<std::unique_ptr<CalibrationSession>> Create(const SessionOptions& options);
  ~CalibrationSession();  // cancels and joins a running solve
  CalibrationSession(const CalibrationSession&) = delete;
  CalibrationSession& operator=(const CalibrationSession&) = delete;

  const SessionOptions& options() const { return options_; }

  // One camera frame (8-bit grey or BGR) at time_s (seconds, any origin, increasing).
  FrameFeedback ProcessFrame(const cv::Mat& image, double time_s);
  // One stereo frame; both images must show the whole board for a capture.
  FrameFeedback ProcessStereoFrame(const cv::Mat& left, const cv::Mat& right, double time_s);

  // Adds the last processed frame whose board was found and usable, novel or not; returns
  // its id. Error when there is none.
  Expected<int> CaptureLastFrame();
  // Adds a view detected elsewhere (loaded from files). Quality is assessed here.
  Expected<int> AddView(const ChessboardDetection& detection, const std::string& name,
                        const std::optional<ChessboardDetection>& right = std::nullopt);
  Status RemoveView(int id);
  void ClearViews();
  void SetAutoCapture(bool enabled);

  std::vector<CapturedView> Views() const;  // a copy, in capture order
  int ViewCount() const;
  CoverageSummary Coverage() const;

  // Starts the solve and report on a worker thread over a copy of the views. Error when a
  // solve is running or there are too few views.
  Status StartSolve(const CalibrationJobOptions& options);
  SolveStatus PollSolve() const;
  void CancelSolve();
  // The finished solve's result, once (then the state goes back to idle). A finished mono or
  // stereo solve also sharpens later tilt estimates (its camera is used).
  std::optional<Expected<CalibrationReport>> TakeSolveResult();

 private:
  explicit CalibrationSession(const SessionOptions& options);
  FrameFeedback Process(const cv::Mat& left, const cv::Mat* right, double time_s);
  int AddLocked(CapturedView view);
  void RebuildCoverageLocked();
  void JoinWorker();

  SessionOptions options_;
  mutable std::mutex mutex_;
  cv::Size image_size_;
  std::vector<CapturedView> views_;
  std::unique_ptr<CoverageTracker> coverage_;
  int next_id_ = 1;
  std::vector<cv::Point2f> previous_corners_;
  double previous_time_s_ = 0.0;
  double still_since_s_ = -1.0;
  double last_capture_s_ = -1e9;
  std::optional<CapturedView> last_usable_;
  std::optional<CameraModel> camera_;  // from the last finished solve

  // Solve worker.
  std::thread worker_;
  std::atomic<bool> cancel_{false};
  mutable std::mutex solve_mutex_;
  SolveStatus solve_status_;
  std::optional<Expected<CalibrationReport>> solve_result_;
};

}  // namespace anthesis::calibration
