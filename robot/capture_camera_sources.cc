#include "robot/capture_camera_sources.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "robot/internal/frame_pacing.h"

namespace anthesis::robot {
namespace {

namespace fs = std::filesystem;

std::string Ms(std::chrono::milliseconds t) { return std::to_string(t.count()) + " ms"; }

std::string SizeText(const cv::VideoCapture& cap) {
  return std::to_string(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH))) + "x" +
         std::to_string(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT)));
}

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// V4L2 device

V4L2CameraSource::V4L2CameraSource(std::string device, cv::VideoCapture capture)
    : device_(std::move(device)), capture_(std::move(capture)) {
  thread_ = std::thread([this] { CaptureLoop(); });
}

V4L2CameraSource::~V4L2CameraSource() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  frame_ready_.notify_all();
  if (thread_.joinable()) thread_.join();  // a read returns within a frame (or V4L2's timeout)
}

Expected<std::unique_ptr<V4L2CameraSource>> V4L2CameraSource::Open(const std::string& device,
                                                                   int width, int height,
                                                                   double fps) {
  const std::string path = AllDigits(device) ? "/dev/video" + device : device;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return MakeError(ErrorCode::kNotFound, "no V4L2 camera device '" + path + "' (is it plugged in?)");
  }
  cv::VideoCapture capture;
  try {
    capture.open(path, cv::CAP_V4L2);
    if (capture.isOpened() && width > 0 && height > 0) {
      capture.set(cv::CAP_PROP_FRAME_WIDTH, width);
      capture.set(cv::CAP_PROP_FRAME_HEIGHT, height);
    }
    if (capture.isOpened() && fps > 0) capture.set(cv::CAP_PROP_FPS, fps);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kIoError, "cannot open V4L2 device '" + path + "': " + e.what());
  }
  if (!capture.isOpened()) {
    return MakeError(ErrorCode::kIoError, "cannot open '" + path +
                                              "' as a V4L2 camera (busy, no permission, or not a "
                                              "capture device)");
  }
  return std::unique_ptr<V4L2CameraSource>(new V4L2CameraSource(path, std::move(capture)));
}

void V4L2CameraSource::CaptureLoop() {
  int failures = 0;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) return;
    }
    cv::Mat image;
    bool ok = false;
    try {
      ok = capture_.read(image) && !image.empty();
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) {
      // A few failed reads happen (start-up, a dropped frame); many in a row: the device is gone.
      if (++failures >= 25) {
        std::lock_guard<std::mutex> lock(mutex_);
        failed_ = true;
        frame_ready_.notify_all();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    failures = 0;
    cv::Mat bgr = internal::ToBgr8(image);
    std::lock_guard<std::mutex> lock(mutex_);
    newest_ = std::move(bgr);
    newest_us_ = NowUs();
    ++newest_sequence_;
    frame_ready_.notify_all();
  }
}

Expected<Frame> V4L2CameraSource::Next(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool ready = frame_ready_.wait_for(lock, timeout, [this] {
    return newest_sequence_ > delivered_sequence_ || failed_ || stop_;
  });
  if (newest_sequence_ > delivered_sequence_ && !newest_.empty()) {
    delivered_sequence_ = newest_sequence_;
    Frame frame;
    frame.image = newest_;
    frame.timestamp_us = newest_us_;
    frame.sequence = newest_sequence_;
    return frame;
  }
  if (failed_) {
    return MakeError(ErrorCode::kNotFound, "V4L2 camera '" + device_ + "' stopped delivering frames");
  }
  (void)ready;
  return MakeError(ErrorCode::kTimeout, "no frame from V4L2 camera '" + device_ + "' within " + Ms(timeout));
}

std::string V4L2CameraSource::Describe() const { return "V4L2 camera " + device_; }

// ---------------------------------------------------------------------------------------------
// Video file

VideoFileCameraSource::VideoFileCameraSource(fs::path path, cv::VideoCapture capture, bool loop,
                                             double fps)
    : path_(std::move(path)), capture_(std::move(capture)), loop_(loop), fps_(fps) {}

namespace {

Expected<cv::VideoCapture> OpenVideo(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return MakeError(ErrorCode::kNotFound, "video file '" + path.string() + "' does not exist");
  if (fs::is_directory(path, ec)) {
    std::string message = path.string();
    message.append(" is a folder, not a video file");
    return MakeError(ErrorCode::kInvalidArgument, message);
  }
  cv::VideoCapture capture;
  try {
    // FFmpeg reads every container we meet; other backends only add noise on stderr when they
    // fail (GStreamer, image sequences).
    capture.open(path.string(), cv::CAP_FFMPEG);
  } catch (const cv::Exception&) {
    capture.release();
  }
  if (!capture.isOpened()) {
    return MakeError(ErrorCode::kParseError,
                     "cannot decode video file '" + path.string() + "' (corrupt or unsupported format)");
  }
  return capture;
}

}  // namespace

Expected<std::unique_ptr<VideoFileCameraSource>> VideoFileCameraSource::Open(const fs::path& path,
                                                                             bool loop, double fps) {
  auto capture = OpenVideo(path);
  if (!capture.ok()) return capture.error();
  return std::unique_ptr<VideoFileCameraSource>(
      new VideoFileCameraSource(path, std::move(capture).value(), loop, fps));
}

Expected<Frame> VideoFileCameraSource::Next(std::chrono::milliseconds timeout) {
  if (at_end_) return MakeError(ErrorCode::kNotFound, "end of video file '" + path_.string() + "'");
  if (!internal::PaceFrame(fps_, &next_due_us_, timeout)) {
    return MakeError(ErrorCode::kTimeout, "next video frame not due within " + Ms(timeout));
  }
  cv::Mat image;
  bool ok = false;
  try {
    ok = capture_.read(image) && !image.empty();
    if (!ok && loop_ && sequence_ > 0) {
      // Reopen rather than seek: works for every container and codec.
      auto reopened = OpenVideo(path_);
      if (!reopened.ok()) return reopened.error();
      capture_ = std::move(reopened).value();
      ok = capture_.read(image) && !image.empty();
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kParseError, "cannot decode a frame of '" + path_.string() + "': " + e.what());
  }
  if (!ok) {
    at_end_ = true;
    return MakeError(ErrorCode::kNotFound, "end of video file '" + path_.string() + "' after " +
                                               std::to_string(sequence_) + " frames");
  }
  Frame frame;
  frame.image = internal::ToBgr8(image);
  if (frame.image.empty()) {
    return MakeError(ErrorCode::kUnsupported, "video '" + path_.string() + "' has an unsupported pixel format");
  }
  frame.timestamp_us = NowUs();
  frame.sequence = ++sequence_;
  return frame;
}

std::string VideoFileCameraSource::Describe() const {
  const double fps = capture_.get(cv::CAP_PROP_FPS);
  return "video file " + path_.string() + " (" + SizeText(capture_) + ", " +
         std::to_string(static_cast<int>(std::lround(fps))) + " fps" + (loop_ ? ", looping" : "") + ")";
}

// ---------------------------------------------------------------------------------------------
// Image folder

ImageFolderCameraSource::ImageFolderCameraSource(fs::path folder, std::vector<fs::path> files,
                                                 bool loop, double fps)
    : folder_(std::move(folder)), files_(std::move(files)), loop_(loop), fps_(fps) {}

Expected<std::unique_ptr<ImageFolderCameraSource>> ImageFolderCameraSource::Open(
    const fs::path& folder, bool loop, double fps) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) {
    return MakeError(ErrorCode::kNotFound, "image folder '" + folder.string() + "' does not exist");
  }
  if (!fs::is_directory(folder, ec)) {
    // (Built with append: g++ 12 warns falsely about "'" + string.)
    std::string message = folder.string();
    message.append(" is a file, not a folder");
    return MakeError(ErrorCode::kInvalidArgument, message);
  }
  static const std::set<std::string> kExtensions = {".png", ".jpg", ".jpeg", ".bmp", ".tif",
                                                    ".tiff", ".ppm", ".pgm", ".pnm", ".webp"};
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (kExtensions.count(ext) != 0) files.push_back(entry.path());
  }
  if (ec) return MakeError(ErrorCode::kIoError, "cannot list folder '" + folder.string() + "': " + ec.message());
  if (files.empty()) {
    return MakeError(ErrorCode::kNotFound, "no images (png, jpg, bmp, tif, ppm, pgm, webp) in folder '" +
                                               folder.string() + "'");
  }
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return a.filename().string() < b.filename().string();
  });
  return std::unique_ptr<ImageFolderCameraSource>(
      new ImageFolderCameraSource(folder, std::move(files), loop, fps));
}

Expected<Frame> ImageFolderCameraSource::Next(std::chrono::milliseconds timeout) {
  if (index_ >= files_.size()) {
    if (!loop_) {
      return MakeError(ErrorCode::kNotFound, "end of image folder '" + folder_.string() + "' (" +
                                                 std::to_string(files_.size()) + " images)");
    }
    index_ = 0;
  }
  if (!internal::PaceFrame(fps_, &next_due_us_, timeout)) {
    return MakeError(ErrorCode::kTimeout, "next image not due within " + Ms(timeout));
  }
  const fs::path& file = files_[index_++];
  cv::Mat image;
  try {
    image = cv::imread(file.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) {
    return MakeError(ErrorCode::kParseError, "cannot read image '" + file.string() + "' (corrupt or not an image)");
  }
  Frame frame;
  frame.image = std::move(image);
  frame.timestamp_us = NowUs();
  frame.sequence = ++sequence_;
  return frame;
}

std::string ImageFolderCameraSource::Describe() const {
  return "image folder " + folder_.string() + " (" + std::to_string(files_.size()) + " images" +
         (loop_ ? ", looping" : "") + ")";
}

}  // namespace anthesis::robot
