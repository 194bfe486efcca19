// Real camera sources: a V4L2 device and a video file (both through OpenCV's videoio), and a
// folder of still images.
#pragma once

#include <condition_variable>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/videoio.hpp>

#include "robot/camera_source.h"

namespace anthesis::robot {

// A live V4L2 device. A capture thread reads continuously and keeps only the newest frame, so
// Next() never returns a stale, buffered image, and a device that stops answering shows up as
// kTimeout instead of a hang.
class V4L2CameraSource : public CameraSource {
 public:
  // `device`: "/dev/video0" or an index "0". Fails with kNotFound for a missing device and
  // kIoError for one that exists but cannot be opened (busy, not a capture device).
  static Expected<std::unique_ptr<V4L2CameraSource>> Open(const std::string& device, int width = 0,
                                                          int height = 0, double fps = 0.0);
  ~V4L2CameraSource() override;

  Expected<Frame> Next(std::chrono::milliseconds timeout) override;
  std::string Describe() const override;

 private:
  V4L2CameraSource(std::string device, cv::VideoCapture capture);
  void CaptureLoop();

  const std::string device_;
  cv::VideoCapture capture_;  // used by the capture thread only
  std::mutex mutex_;
  std::condition_variable frame_ready_;
  cv::Mat newest_;          // guarded by mutex_
  TimestampUs newest_us_ = 0;
  int64_t newest_sequence_ = 0;
  int64_t delivered_sequence_ = 0;
  bool failed_ = false;     // the device stopped delivering for good
  bool stop_ = false;
  std::thread thread_;
};

// A video file, frame by frame.
class VideoFileCameraSource : public CameraSource {
 public:
  // Fails with kNotFound for a missing file, kParseError for one no backend can decode.
  static Expected<std::unique_ptr<VideoFileCameraSource>> Open(const std::filesystem::path& path,
                                                               bool loop = false, double fps = 0.0);

  Expected<Frame> Next(std::chrono::milliseconds timeout) override;
  bool AtEnd() const override { return at_end_; }
  std::string Describe() const override;

 private:
  VideoFileCameraSource(std::filesystem::path path, cv::VideoCapture capture, bool loop, double fps);

  const std::filesystem::path path_;
  cv::VideoCapture capture_;
  const bool loop_;
  const double fps_;
  bool at_end_ = false;
  int64_t sequence_ = 0;
  TimestampUs next_due_us_ = 0;
};

// The image files of a folder, sorted by file name; loops or ends.
class ImageFolderCameraSource : public CameraSource {
 public:
  // Fails with kNotFound for a missing folder or one without images.
  static Expected<std::unique_ptr<ImageFolderCameraSource>> Open(const std::filesystem::path& folder,
                                                                 bool loop = false, double fps = 0.0);

  // An unreadable file gives kParseError naming it; the next call moves on to the next file.
  Expected<Frame> Next(std::chrono::milliseconds timeout) override;
  bool AtEnd() const override { return !loop_ && index_ >= files_.size(); }
  std::string Describe() const override;
  const std::vector<std::filesystem::path>& files() const { return files_; }

 private:
  ImageFolderCameraSource(std::filesystem::path folder, std::vector<std::filesystem::path> files,
                          bool loop, double fps);

  const std::filesystem::path folder_;
  const std::vector<std::filesystem::path> files_;
  const bool loop_;
  const double fps_;
  size_t index_ = 0;
  int64_t sequence_ = 0;
  TimestampUs next_due_us_ = 0;
};

}  // namespace anthesis::robot
