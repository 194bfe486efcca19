#include "calibration/camera_model.h"

#include <cmath>

#include <Eigen/Dense>

namespace anthesis::calibration {

const char* LensModelName(LensModel model) {
  switch (model) {
    case LensModel::kPinhole5: return "pinhole5";
    case LensModel::kPinhole8: return "pinhole8";
    case LensModel::kFisheye: return "fisheye";
  }
  return "unknown";
}

Expected<LensModel> ParseLensModel(const std::string& name) {
  if (name == "pinhole5" || name == "pinhole" || name == "plumb_bob") return LensModel::kPinhole5;
  if (name == "pinhole8" || name == "rational" || name == "rational_polynomial") {
    return LensModel::kPinhole8;
  }
  if (name == "fisheye" || name == "equidistant") return LensModel::kFisheye;
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown lens model '" + name + "' (use pinhole5, pinhole8 or fisheye)");
}

int DistortionCount(LensModel model) {
  switch (model) {
    case LensModel::kPinhole5: return 5;
    case LensModel::kPinhole8: return 8;
    case LensModel::kFisheye: return 4;
  }
  return 0;
}

CameraModel CameraModel::Ideal(int width, int height, double f, double cx, double cy) {
  CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = f;
  camera.fy = f;
  camera.cx = cx;
  camera.cy = cy;
  camera.lens = LensModel::kPinhole5;
  camera.distortion.assign(5, 0.0);
  return camera;
}

Status CameraModel::Validate() const {
  if (width <= 0 || height <= 0) {
    return MakeError(ErrorCode::kInvalidArgument, "camera image size must be positive, got " +
                                                      std::to_string(width) + "x" +
                                                      std::to_string(height));
  }
  for (double v : {fx, fy, cx, cy}) {
    if (!std::isfinite(v)) {
      return MakeError(ErrorCode::kInvalidArgument, "camera intrinsics must be finite numbers");
    }
  }
  if (fx <= 0 || fy <= 0) {
    return MakeError(ErrorCode::kInvalidArgument, "camera focal lengths must be positive");
  }
  if (static_cast<int>(distortion.size()) != DistortionCount(lens)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string("lens model ") + LensModelName(lens) + " needs " +
                         std::to_string(DistortionCount(lens)) + " distortion coefficients, got " +
                         std::to_string(distortion.size()));
  }
  for (double d : distortion) {
    if (!std::isfinite(d)) {
      return MakeError(ErrorCode::kInvalidArgument, "distortion coefficients must be finite");
    }
  }
  return Status::Ok();
}

cv::Matx33d CameraModel::K() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }

cv::Mat CameraModel::DistortionMat() const {
  cv::Mat d(1, static_cast<int>(distortion.size()), CV_64F);
  for (size_t i = 0; i < distortion.size(); ++i) d.at<double>(0, static_cast<int>(i)) = distortion[i];
  return d;
}

Eigen::Matrix3d CameraModel::KEigen() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& p) const {
  auto coef = [&](size_t i) { return i < distortion.size() ? distortion[i] : 0.0; };
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  if (lens == LensModel::kFisheye) {
    const double r = std::sqrt(r2);
    if (r < 1e-12) return p;
    const double theta = std::atan(r);
    const double t2 = theta * theta;
    const double theta_d =
        theta * (1 + t2 * (coef(0) + t2 * (coef(1) + t2 * (coef(2) + t2 * coef(3)))));
    return p * (theta_d / r);
  }
  const double k1 = coef(0), k2 = coef(1), p1 = coef(2), p2 = coef(3), k3 = coef(4);
  double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  if (lens == LensModel::kPinhole8) {
    radial /= 1 + r2 * (coef(5) + r2 * (coef(6) + r2 * coef(7)));
  }
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {xd, yd};
}

Eigen::Vector2d CameraModel::Undistort(const Eigen::Vector2d& target) const {
  // Newton on Distort(p) = target with a numerical Jacobian; starts from the target itself,
  // which is close for the distortions real lenses have.
  Eigen::Vector2d p = target;
  constexpr double kStep = 1e-7;
  for (int iter = 0; iter < 30; ++iter) {
    const Eigen::Vector2d residual = Distort(p) - target;
    if (residual.squaredNorm() < 1e-26) break;
    Eigen::Matrix2d jacobian;
    jacobian.col(0) = (Distort(p + Eigen::Vector2d(kStep, 0)) - Distort(p - Eigen::Vector2d(kStep, 0))) / (2 * kStep);
    jacobian.col(1) = (Distort(p + Eigen::Vector2d(0, kStep)) - Distort(p - Eigen::Vector2d(0, kStep))) / (2 * kStep);
    const double det = jacobian.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) break;
    Eigen::Vector2d step = jacobian.inverse() * residual;
    // Damp big steps: far outside the image a polynomial lens model can fold over.
    const double norm = step.norm();
    if (norm > 0.5) step *= 0.5 / norm;
    p -= step;
  }
  return p;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& point) const {
  if (!(point.z() > 0)) return {std::nan(""), std::nan("")};
  const Eigen::Vector2d d = Distort({point.x() / point.z(), point.y() / point.z()});
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector3d CameraModel::PixelRay(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

Eigen::Vector2d CameraModel::UndistortPixel(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
  return {fx * n.x() + cx, fy * n.y() + cy};
}

Eigen::Vector3d CameraModel::BackProject(const Eigen::Vector2d& pixel, double depth_z) const {
  const Eigen::Vector2d n = Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
  return {n.x() * depth_z, n.y() * depth_z, depth_z};
}

}  // namespace anthesis::calibration
