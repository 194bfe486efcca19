// Camera sources: anything that yields robot::Frame images — the simulated camera (the scene
// renderer at a settable pose), a V4L2 device, a video file, or a folder of images. One
// interface, so the GUI, the missions and the tests do not care which one they read.
//
// Errors are values: Next() returns kTimeout when no frame arrived in time, kNotFound when a
// device disappeared or a finite source has no more frames (then AtEnd() is true), kParseError
// for an undecodable file (the source moves on to the next one). Opening a source that does not
// exist fails with kNotFound and a one-line message naming it.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "calibration/base/expected.h"
#include "robot/frame.h"

namespace anthesis::robot {

class CameraSource {
 public:
  virtual ~CameraSource() = default;

  // The next frame (CV_8UC3 BGR), waiting at most `timeout` for it.
  virtual Expected<Frame> Next(std::chrono::milliseconds timeout) = 0;

  // A finite source (video or folder without looping) has delivered its last frame.
  virtual bool AtEnd() const { return false; }

  // One line for the operator: "video file /data/run3.avi (640x480, 30 fps)".
  virtual std::string Describe() const = 0;
};

enum class CameraSourceKind {
  kSimulated,    // the scene renderer (robot/sim_camera_source.h)
  kV4L2,         // a V4L2 device: /dev/videoN or its index
  kVideoFile,    // any file FFmpeg reads (avi, mp4, mkv...)
  kImageFolder,  // png/jpg/bmp/tif/ppm/pgm files, in name order
};
const char* CameraSourceKindName(CameraSourceKind kind);  // "sim", "v4l2", "video", "folder"

// What to open, as the GUI and the command line describe it.
struct CameraSourceSpec {
  CameraSourceKind kind = CameraSourceKind::kImageFolder;
  std::string location;  // device path or index, file path, folder path (unused for kSimulated)
  bool loop = false;     // video and folder: start again after the last frame
  double fps = 0.0;      // pacing: deliver at most this many frames per second (0 = as fast as read)
  int width = 0;         // V4L2: requested capture size (0 = the device's default)
  int height = 0;

  Status Validate() const;
};

// Parses "kind:location[?loop][&fps=N][&size=WxH]", e.g. "v4l2:/dev/video0?size=640x480",
// "video:/data/run.avi?loop", "folder:/data/frames?loop&fps=10". Kinds: v4l2, video, folder.
Expected<CameraSourceSpec> ParseCameraSourceSpec(const std::string& text);

// Opens a V4L2 device, video file or image folder. (The simulated source needs a world: make it
// with SimulatedCameraSource directly.)
Expected<std::unique_ptr<CameraSource>> OpenCameraSource(const CameraSourceSpec& spec);

}  // namespace anthesis::robot
