// `anthesis calib show FILE [--with FILE2] [--json]` prints what a camera file holds;
// `anthesis calib convert IN OUT --to opencv|ros [--with FILE2] [--image-size WxH]` converts.
// Both read OpenCV FileStorage (the samples' layouts) and ROS camera_info files.
#include <cstdio>
#include <iostream>

#include "calibration/camera_file.h"
#include "gui/cli/calibration_json.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"

namespace anthesis::cli {

namespace fs = std::filesystem;
namespace cal = anthesis::calibration;

namespace {

cal::CalibrationFile Load(const std::string& command, const std::string& path, const std::string& with) {
  return OrFail(command, with.empty() ? cal::LoadCalibrationFile(path) : cal::LoadCalibrationFiles(path, with));
}

void PrintCamera(const char* name, const cal::CameraModel& c, bool size_known) {
  std::printf("%s: %s", name, cal::LensModelName(c.lens));
  if (size_known) {
    std::printf(", %dx%d, field of view %.1f x %.1f deg\n", c.width, c.height, FieldOfViewDeg(c, true), FieldOfViewDeg(c, false));
  } else {
    std::printf(", image size not recorded\n");
  }
  std::printf("  fx %.6f  fy %.6f  cx %.6f  cy %.6f\n", c.fx, c.fy, c.cx, c.cy);
  const std::vector<std::string> names = cal::IntrinsicNames(c.lens);
  std::printf("  distortion");
  for (size_t i = 0; i < c.distortion.size(); ++i) std::printf("  %s %.8g", names[i + 4].c_str(), c.distortion[i]);
  std::printf("\n");
}

void Show(const std::string& path, const std::string& with, bool json) {
  const cal::CalibrationFile file = Load("calib show", path, with);
  if (json) {
    nlohmann::json j = CalibrationFileJson(file);
    j["file"] = path;
    if (!with.empty()) j["with"] = with;
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::printf("%s: %s (%s)\n", path.c_str(), file.layout.c_str(), cal::CalibrationFileFormatName(file.format));
  if (!file.camera_name.empty()) std::printf("camera name: %s\n", file.camera_name.c_str());
  if (file.camera) PrintCamera(file.right ? "left camera" : "camera", *file.camera, file.image_size_known);
  if (file.right) PrintCamera("right camera", *file.right, file.image_size_known);
  if (file.right_from_left) {
    const Eigen::AngleAxisd aa(file.right_from_left->rotation);
    const Eigen::Vector3d t = file.right_from_left->translation;
    std::printf("right from left: rotation %.4f deg about (%.4f, %.4f, %.4f), T (%.6f, %.6f, %.6f), baseline %.6f\n",
                aa.angle() * 180 / M_PI, aa.axis().x(), aa.axis().y(), aa.axis().z(), t.x(), t.y(), t.z(), t.norm());
  }
  if (file.rectification) std::printf("rectification: R1 R2 P1 P2%s stored\n", file.rectification->q.empty() ? "" : " Q");
  if (file.ros_projection) {
    const cv::Matx34d& p = *file.ros_projection;
    std::printf("ROS projection: fx' %.6f  fy' %.6f  cx' %.6f  cy' %.6f  Tx %.6f\n", p(0, 0), p(1, 1), p(0, 2), p(1, 2), p(0, 3));
  }
  if (std::isfinite(file.rms_px)) std::printf("reprojection RMS: %.4f px\n", file.rms_px);
  if (!file.camera_std_dev.empty() && file.camera) {
    const std::vector<std::string> names = cal::IntrinsicNames(file.camera->lens);
    std::printf("std devs:");
    for (size_t i = 0; i < std::min(names.size(), file.camera_std_dev.size()); ++i) {
      std::printf("  %s %.3g", names[i].c_str(), file.camera_std_dev[i]);
    }
    std::printf("\n");
  }
}

void Convert(const std::string& in, const std::string& out, const std::string& to, const std::string& with,
             const std::string& image_size) {
  const std::string command = "calib convert";
  const cal::CalibrationFileFormat format = OrFail(command, cal::ParseCalibrationFileFormat(to));
  cal::CalibrationFile file = Load(command, in, with);
  if (!file.camera) {
    Fail(command, MakeError(ErrorCode::kInvalidArgument,
                            "'" + in + "' holds no camera intrinsics (an extrinsics-only file? pass the intrinsics with --with)"));
  }
  if (!image_size.empty()) {
    int w = 0;
    int h = 0;
    char x = 0;
    char extra = 0;
    if (std::sscanf(image_size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || x != 'x' || w <= 0 || h <= 0) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, "image size '" + image_size + "' is not WIDTHxHEIGHT"));
    }
    if (file.image_size_known && (file.camera->width != w || file.camera->height != h)) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, "'" + in + "' records " + std::to_string(file.camera->width) + "x" +
                                                               std::to_string(file.camera->height) + ", not " + image_size));
    }
    for (std::optional<cal::CameraModel>* c : {&file.camera, &file.right}) {
      if (*c) {
        (*c)->width = w;
        (*c)->height = h;
      }
    }
    file.image_size_known = true;
    OrFail(command, file.Validate());
  }
  const fs::path out_path(out);
  if (out_path.has_parent_path()) OrFail(command, EnsureDirectory(out_path.parent_path()));
  std::vector<fs::path> written;
  if (format == cal::CalibrationFileFormat::kRos) {
    written = OrFail(command, cal::SaveRosFiles(out_path, file));
  } else {
    OrFail(command, cal::SaveOpenCvFile(out_path, file));
    written.push_back(out_path);
  }
  for (const fs::path& p : written) std::printf("wrote %s\n", p.string().c_str());
}

}  // namespace

void RegisterCalibShowCommand(CLI::App& calib) {
  auto* cmd = calib.add_subcommand("show", "Print what a camera calibration file holds (OpenCV or ROS)");
  auto path = std::make_shared<std::string>();
  auto with = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("file", *path, "Calibration file")->required();
  cmd->add_option("--with", *with, "Second file of the same calibration (stereo extrinsics.yml, or the right camera_info)");
  cmd->add_flag("--json", *json, "Print as JSON (docs/json/calib-show.md)");
  cmd->callback([path, with, json] { Show(*path, *with, *json); });
}

void RegisterCalibConvertCommand(CLI::App& calib) {
  auto* cmd = calib.add_subcommand("convert", "Convert a calibration file between OpenCV and ROS camera_info");
  auto in = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto to = std::make_shared<std::string>();
  auto with = std::make_shared<std::string>();
  auto size = std::make_shared<std::string>();
  cmd->add_option("in", *in, "Calibration file to read")->required();
  cmd->add_option("out", *out, "File to write (ROS stereo: OUT_left and OUT_right)")->required();
  cmd->add_option("--to", *to, "Output format: opencv or ros")->required();
  cmd->add_option("--with", *with, "Second input file of the same calibration");
  cmd->add_option("--image-size", *size, "WIDTHxHEIGHT, for inputs that do not record it (ROS needs it)");
  cmd->callback([in, out, to, with, size] { Convert(*in, *out, *to, *with, *size); });
}

}  // namespace anthesis::cli
