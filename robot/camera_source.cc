#include "robot/camera_source.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "robot/capture_camera_sources.h"

namespace anthesis::robot {
namespace {

Error Invalid(const std::string& what) { return MakeError(ErrorCode::kInvalidArgument, what); }

}  // namespace

const char* CameraSourceKindName(CameraSourceKind kind) {
  switch (kind) {
    case CameraSourceKind::kSimulated: return "sim";
    case CameraSourceKind::kV4L2: return "v4l2";
    case CameraSourceKind::kVideoFile: return "video";
    case CameraSourceKind::kImageFolder: return "folder";
  }
  return "unknown";
}

Status CameraSourceSpec::Validate() const {
  if (kind != CameraSourceKind::kSimulated && location.empty()) {
    return Invalid(std::string("camera source '") + CameraSourceKindName(kind) + "' needs a location");
  }
  if (!std::isfinite(fps) || fps < 0.0 || fps > 1000.0) {
    return Invalid("camera source fps must be in [0, 1000]");
  }
  if (width < 0 || height < 0 || (width == 0) != (height == 0) || width > 16384 || height > 16384) {
    return Invalid("camera source size needs both width and height (or neither), up to 16384");
  }
  return Status::Ok();
}

Expected<CameraSourceSpec> ParseCameraSourceSpec(const std::string& text) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos) {
    return Invalid("camera source '" + text + "' must look like kind:location (v4l2:/dev/video0, "
                   "video:/path/file.avi, folder:/path/images)");
  }
  CameraSourceSpec spec;
  const std::string kind = text.substr(0, colon);
  if (kind == "v4l2") {
    spec.kind = CameraSourceKind::kV4L2;
  } else if (kind == "video") {
    spec.kind = CameraSourceKind::kVideoFile;
  } else if (kind == "folder") {
    spec.kind = CameraSourceKind::kImageFolder;
  } else {
    return Invalid("unknown camera source kind '" + kind + "' (use v4l2, video or folder)");
  }
  std::string rest = text.substr(colon + 1);
  const size_t query = rest.find('?');
  spec.location = rest.substr(0, query);
  if (query != std::string::npos) {
    std::stringstream options(rest.substr(query + 1));
    std::string option;
    while (std::getline(options, option, '&')) {
      if (option == "loop") {
        spec.loop = true;
      } else if (option.rfind("fps=", 0) == 0) {
        try {
          size_t used = 0;
          spec.fps = std::stod(option.substr(4), &used);
          if (used != option.size() - 4) throw std::invalid_argument(option);
        } catch (const std::exception&) {
          return Invalid("camera source option '" + option + "' needs a number");
        }
      } else if (option.rfind("size=", 0) == 0) {
        char x = 0, extra = 0;
        if (std::sscanf(option.c_str() + 5, "%d%c%d%c", &spec.width, &x, &spec.height, &extra) != 3 ||
            x != 'x') {
          return Invalid("camera source option '" + option + "' must look like size=640x480");
        }
      } else if (!option.empty()) {
        return Invalid("unknown camera source option '" + option + "' (use loop, fps=N, size=WxH)");
      }
    }
  }
  ANTHESIS_RETURN_IF_ERROR(spec.Validate());
  return spec;
}

Expected<std::unique_ptr<CameraSource>> OpenCameraSource(const CameraSourceSpec& spec) {
  ANTHESIS_RETURN_IF_ERROR(spec.Validate());
  auto upcast = [](auto opened) -> Expected<std::unique_ptr<CameraSource>> {
    if (!opened.ok()) return opened.error();
    return std::unique_ptr<CameraSource>(std::move(opened).value());
  };
  switch (spec.kind) {
    case CameraSourceKind::kV4L2:
      return upcast(V4L2CameraSource::Open(spec.location, spec.width, spec.height, spec.fps));
    case CameraSourceKind::kVideoFile:
      return upcast(VideoFileCameraSource::Open(spec.location, spec.loop, spec.fps));
    case CameraSourceKind::kImageFolder:
      return upcast(ImageFolderCameraSource::Open(spec.location, spec.loop, spec.fps));
    case CameraSourceKind::kSimulated:
      break;
  }
  return MakeError(ErrorCode::kUnsupported,
                   "the simulated camera needs a world: create a SimulatedCameraSource");
}

}  // namespace anthesis::robot
