// Camera calibration files, read and written: OpenCV FileStorage (YAML, also XML/JSON on
// read) in the layouts OpenCV's samples write (camera_matrix / distortion_coefficients /
// image_width / image_height, the stereo sample's M1 D1 M2 D2 R T R1 R2 P1 P2 Q, the
// interactive-calibration app's cameraMatrix / dist_coeffs / cameraResolution), and ROS
// camera_info YAML as ROS camera_calibration writes it. Loading rejects malformed,
// incomplete, NaN or inconsistent files with a one-line message.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/mono_calibration.h"
#include "calibration/rigid3.h"
#include "calibration/stereo_calibration.h"

namespace anthesis::calibration {

enum class CalibrationFileFormat { kOpenCv, kRos };
const char* CalibrationFileFormatName(CalibrationFileFormat format);  // "opencv", "ros"
Expected<CalibrationFileFormat> ParseCalibrationFileFormat(const std::string& name);

struct CalibrationFile {
  CalibrationFileFormat format = CalibrationFileFormat::kOpenCv;  // the format it was read from
  std::string layout;               // which layout was recognised, e.g. "opencv stereo (M1 D1 M2 D2 R T)"
  std::optional<CameraModel> camera;  // the camera, or the left camera of a stereo pair
  std::optional<CameraModel> right;   // the right camera
  std::optional<Rigid3> right_from_left;  // stereo R, T (point_in_right = R * point_in_left + T)
  std::optional<Rectification> rectification;  // stored R1 R2 P1 P2 (Q) of a stereo pair
  // False when the file does not record the image size (the stereo sample's intrinsics.yml):
  // the cameras' width and height are then 0.
  bool image_size_known = true;
  std::string camera_name;  // ROS camera_name
  // ROS camera_info's own rectification (3x3) and projection (3x4) of this one camera.
  std::optional<cv::Matx33d> ros_rectification;
  std::optional<cv::Matx34d> ros_projection;
  double rms_px = std::nan("");  // avg_reprojection_error when stored
  // One-sigma uncertainties when stored: IntrinsicNames order (fx fy cx cy, distortion).
  std::vector<double> camera_std_dev;
  std::vector<double> right_std_dev;

  // Every stored value finite and consistent: positive focal lengths, a distortion vector of
  // the lens model's length, principal points inside known image sizes, R a rotation.
  Status Validate() const;
};

// Reads any supported file, telling the formats apart by their content.
Expected<CalibrationFile> LoadCalibrationFile(const std::filesystem::path& path);

// Reads two files of one calibration: the stereo sample's intrinsics.yml + extrinsics.yml, or
// a left and a right ROS camera_info (whose R and P give the relative pose).
Expected<CalibrationFile> LoadCalibrationFiles(const std::filesystem::path& first, const std::filesystem::path& second);

// OpenCV FileStorage YAML: a single camera in the calibration sample's layout, a stereo pair
// in the stereo sample's (M1 D1 M2 D2 R T R1 R2 P1 P2 Q) plus image_width / image_height.
Status SaveOpenCvFile(const std::filesystem::path& path, const CalibrationFile& file);

// ROS camera_info YAML of one camera: the single camera, or one side of a stereo pair with
// its rectification and projection (`right` picks the right camera).
Status SaveRosFile(const std::filesystem::path& path, const CalibrationFile& file, bool right = false);

// A stereo pair to ROS writes two files: "<stem>_left<ext>" and "<stem>_right<ext>" beside
// `path`; a single camera writes `path`. Returns the files written.
Expected<std::vector<std::filesystem::path>> SaveRosFiles(const std::filesystem::path& path, const CalibrationFile& file);

}  // namespace anthesis::calibration
