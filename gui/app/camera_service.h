// The live camera behind the Camera panel: one thread grabs frames from the source at its
// pace, a second runs the flower detector and draws the overlay on the newest frame (older
// ones are dropped, never queued), and the UI thread picks up the latest result once a frame.
// Nothing here runs on the UI thread except the cheap Latest()/Stats() reads.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>
#include <thread>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "robot/camera_source.h"
#include "robot/frame.h"
#include "vision/detector.h"
#include "vision/overlay.h"

namespace anthesis::gui {

struct CameraOptions {
  bool detection = true;
  vision::Species species = vision::Species::kCantaloupe;
  vision::OverlayOptions overlay;  // the switchable layers; ids and scores are drawn by the panel

  // Same detection (species, on/off) and same overlay layers.
  bool SameDetection(const CameraOptions& other) const;
  bool SameOverlay(const CameraOptions& other) const;
};

// One processed frame.
struct CameraSnapshot {
  int64_t sequence = 0;  // increases with every published snapshot
  robot::Frame frame;
  cv::Mat overlay_bgr;   // the frame with the overlay drawn (or the frame itself)
  std::shared_ptr<const vision::DetectionResult> detections;  // null when detection is off
  std::string detection_error;  // the detector's error for this frame, if any
  double detect_ms = 0.0;
  double overlay_ms = 0.0;
  CameraOptions drawn_with;  // the options this snapshot was made with
};

struct CameraStats {
  bool open = false;
  bool paused = false;
  std::string description;
  std::string error;           // why the capture stopped, if it did
  double capture_fps = 0.0;    // frames grabbed per second (recent)
  double detect_fps = 0.0;     // frames processed per second (recent)
  int64_t frames_captured = 0;
  int64_t frames_processed = 0;
  int64_t frames_dropped = 0;  // grabbed but superseded before detection took them
  int64_t timeouts = 0;        // waits for a frame that ran out (a camera that stalls)
  int64_t unreadable = 0;      // frames the source could not decode (skipped)
  bool stalled = false;        // the last few waits all timed out
};

class CameraService {
 public:
  CameraService();
  ~CameraService();
  CameraService(const CameraService&) = delete;
  CameraService& operator=(const CameraService&) = delete;

  // Starts capturing from `source` (closing the previous one first; the join is short because
  // every wait for a frame is bounded).
  void Open(std::unique_ptr<robot::CameraSource> source);
  void Close();
  void SetOptions(const CameraOptions& options);
  void SetPaused(bool paused);
  void Step();  // while paused: grab exactly one more frame

  std::shared_ptr<const CameraSnapshot> Latest() const;
  CameraStats Stats() const;

 private:
  void CaptureLoop();
  void DetectLoop();

  mutable std::mutex mutex_;
  std::condition_variable capture_wake_;
  std::condition_variable detect_wake_;
  std::unique_ptr<robot::CameraSource> source_;
  std::thread capture_thread_;
  std::thread detect_thread_;
  bool running_ = false;  // both threads run while true
  bool paused_ = false;
  int steps_requested_ = 0;

  // Capture -> detection hand-over: only the newest frame waits.
  std::optional<robot::Frame> pending_frame_;
  bool pending_is_step_ = false;  // pending_frame_ was asked for by Step() while frozen
  CameraOptions options_;
  uint64_t options_revision_ = 0;

  std::shared_ptr<const CameraSnapshot> latest_;
  CameraStats stats_;
  int64_t next_sequence_ = 1;
  std::vector<double> capture_times_s_;  // recent grab times, for the fps
  std::vector<double> detect_times_s_;
};

}  // namespace anthesis::gui
