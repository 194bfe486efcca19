#include "vision/internal/locator_common.h"

#include <algorithm>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vision/triangulation.h"

namespace anthesis::vision::internal {

// Unit ray of a rectified pixel in the rectified frame (unmirrored).
Eigen::Vector3d RectifiedRay(const RectifiedStereo& s, Eigen::Vector2d p) {
  if (s.mirrored()) p.x() = s.image_size().width - 1 - p.x();
  const RectifiedRig& rig = s.rig();
  return Eigen::Vector3d((p.x() - rig.cx) / rig.focal_px, (p.y() - rig.cy) / rig.focal_px, 1.0).normalized();
}

// Angle (deg) between the axis and the direction from the point to the camera centre.
double TiltDeg(const Eigen::Vector3d& point, const Eigen::Vector3d& axis) {
  const double c = std::clamp(axis.dot(-point.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / kPi;
}

// The point of the line a + s n nearest to the ray t r (t > 0), or NaN when they are parallel.
Eigen::Vector3d NearestOnAxis(const Eigen::Vector3d& a, const Eigen::Vector3d& n, const Eigen::Vector3d& r) {
  const double b = n.dot(r);
  const double denom = 1.0 - b * b;
  if (denom < 1e-6) return kNaN3;
  const double s = (b * a.dot(r) - a.dot(n)) / denom;
  return a + s * n;
}

// 3x3 covariance of the point triangulated at rectified pixel p with disparity d, in the
// reference camera frame.
Eigen::Matrix3d CovarianceInLeft(const RectifiedStereo& s, Eigen::Vector2d p, double d, double pixel_sigma,
                                 double disparity_sigma, double baseline_sigma) {
  if (s.mirrored()) p.x() = s.image_size().width - 1 - p.x();
  const auto c = TriangulationCovariance(s.rig(), p, d, {pixel_sigma, disparity_sigma, baseline_sigma});
  if (!c.ok()) return Eigen::Matrix3d::Constant(std::nan(""));
  const Eigen::Matrix3d& r = s.rect_from_left();
  return r.transpose() * *c * r;
}

// Labels of the detections drawn from their contours (CV_16UC1), so every flower's own pixels
// are known even where flowers touch.
cv::Mat LabelImage(const DetectionResult& d, cv::Size size) {
  cv::Mat labels(size, CV_16UC1, cv::Scalar(0));
  for (const FlowerDetection& f : d.flowers) {
    if (f.contour.size() < 3) continue;
    cv::drawContours(labels, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(f.id), cv::FILLED);
  }
  return labels;
}

// The detector's monocular growth axis (camera frame) and its expected error (rad): the
// image direction's error scaled by sin(tilt), and the tilt's from the outline's axis ratio
// (its noise grows with the outline's asymmetry; d tilt = d(b/a) / sin(tilt)).
MonocularAxis MonocularAxisOf(const FlowerDetection& f, const GrowthAxisOptions& o) {
  MonocularAxis m;
  if (!f.growth.valid || !f.growth.axis_in_camera || !std::isfinite(f.growth.orientation_deg)) return m;
  const cv::Vec3d& a = *f.growth.axis_in_camera;
  m.axis = Eigen::Vector3d(a[0], a[1], a[2]).normalized();
  const double tilt = f.growth.tilt_deg * kPi / 180.0;
  const double orientation_sigma = std::min(f.growth.sigma_deg, 180.0) * kPi / 180.0;
  const double ratio_sigma = o.axis_noise * (1.0 + o.asymmetry_gain * f.growth.asymmetry);
  const double tilt_sigma = std::min(ratio_sigma / std::max(std::sin(tilt), 0.2), 0.5);
  m.sigma_rad = std::hypot(std::sin(tilt) * orientation_sigma, tilt_sigma);
  return m;
}
LocatedFlower FromDetection(const FlowerDetection& f) {
  LocatedFlower out;
  out.id = f.id;
  out.bbox = f.bbox;
  out.pistil_px = Eigen::Vector2d(f.pistil.x, f.pistil.y);
  out.centre_px = Eigen::Vector2d(f.ellipse.centre.x, f.ellipse.centre.y);
  out.score = f.score;
  return out;
}
}  // namespace anthesis::vision::internal
