// The camera model every module shares: pinhole intrinsics plus an OpenCV-compatible lens
// distortion (5-term, 8-term rational, or fisheye equidistant). Pixel convention: OpenCV's,
// the centre of the top-left pixel is (0, 0). Camera frame: x right, y down, z forward (mm or
// any unit; projection does not care).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::calibration {

enum class LensModel {
  kPinhole5,  // k1 k2 p1 p2 k3 (OpenCV default)
  kPinhole8,  // k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV CALIB_RATIONAL_MODEL)
  kFisheye,   // k1 k2 k3 k4 (OpenCV cv::fisheye, equidistant)
};

const char* LensModelName(LensModel model);  // "pinhole5", "pinhole8", "fisheye"
Expected<LensModel> ParseLensModel(const std::string& name);
int DistortionCount(LensModel model);  // 5, 8 or 4

struct CameraModel {
  int width = 640;   // image size in pixels
  int height = 480;
  double fx = 833.42;  // focal lengths in pixels
  double fy = 833.73;
  double cx = 316.25;  // principal point in pixels
  double cy = 241.62;
  LensModel lens = LensModel::kPinhole5;
  // Distortion in OpenCV's order; its length must equal DistortionCount(lens).
  std::vector<double> distortion = {0.01436, -0.17403, -0.08447, -0.06694, 0.12799};

  // Paper C's calibrated 640x480 camera (ALGORITHMS.md C3): the default simulated camera.
  static CameraModel PaperC() { return CameraModel{}; }
  // A distortion-free pinhole camera.
  static CameraModel Ideal(int width, int height, double f, double cx, double cy);

  // Checks sizes, finite positive focal lengths and a distortion vector of the right length.
  Status Validate() const;

  cv::Matx33d K() const;
  cv::Mat DistortionMat() const;  // 1xN CV_64F, for OpenCV calls
  Eigen::Matrix3d KEigen() const;

  // Normalised undistorted coordinates (x/z, y/z) -> normalised distorted coordinates.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverse of Distort, by Newton iterations; accurate to ~1e-10 inside the image.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted_normalized) const;

  // 3D point in the camera frame -> distorted pixel. Points with z <= 0 give NaN.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_camera) const;
  // Distorted pixel -> unit ray in the camera frame.
  Eigen::Vector3d PixelRay(const Eigen::Vector2d& pixel) const;
  // Distorted pixel -> undistorted pixel of the same camera without distortion.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& pixel) const;
  // Distorted pixel and depth z (along the optical axis) -> 3D point in the camera frame.
  Eigen::Vector3d BackProject(const Eigen::Vector2d& pixel, double depth_z) const;

  bool InImage(const Eigen::Vector2d& pixel, double margin = 0.0) const {
    return pixel.x() >= -0.5 + margin && pixel.y() >= -0.5 + margin &&
           pixel.x() <= width - 0.5 - margin && pixel.y() <= height - 0.5 - margin;
  }
};

}  // namespace anthesis::calibration
