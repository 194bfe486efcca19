#include "vision/triangulation.h"

#include <cmath>

namespace anthesis::vision {

namespace {

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

Status RectifiedRig::Validate() const {
  if (!(Finite(focal_px) && focal_px > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "rectified focal length must be positive and finite");
  }
  if (!(Finite(cx) && Finite(cy))) return MakeError(ErrorCode::kInvalidArgument, "principal point must be finite");
  if (!(Finite(baseline_mm) && baseline_mm > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "baseline must be positive and finite (got " + std::to_string(baseline_mm) + " mm)");
  }
  return Status::Ok();
}

double DepthFromDisparity(const RectifiedRig& rig, double disparity_px) {
  if (!(disparity_px > 0.0) || !Finite(disparity_px)) return std::nan("");
  return rig.focal_px * rig.baseline_mm / disparity_px;
}

double DisparityFromDepth(const RectifiedRig& rig, double depth_mm) {
  if (!(depth_mm > 0.0) || !Finite(depth_mm)) return std::nan("");
  return rig.focal_px * rig.baseline_mm / depth_mm;
}

Expected<Eigen::Vector3d> TriangulateRectified(const RectifiedRig& rig, const Eigen::Vector2d& left_px,
                                               double disparity_px) {
  ANTHESIS_RETURN_IF_ERROR(rig.Validate());
  if (!left_px.allFinite() || !Finite(disparity_px)) {
    return MakeError(ErrorCode::kInvalidArgument, "triangulation input is not finite");
  }
  if (!(disparity_px > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "disparity must be positive to triangulate (got " + std::to_string(disparity_px) + " px)");
  }
  const double k = rig.baseline_mm / disparity_px;
  return Eigen::Vector3d(k * (left_px.x() - rig.cx), k * (left_px.y() - rig.cy), k * rig.focal_px);
}

Expected<Eigen::Vector3d> TriangulateRectified(const RectifiedRig& rig, const Eigen::Vector2d& left_px,
                                               const Eigen::Vector2d& right_px) {
  if (!right_px.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "triangulation input is not finite");
  return TriangulateRectified(rig, left_px, left_px.x() - right_px.x());
}

Expected<RectifiedObservation> ProjectRectified(const RectifiedRig& rig, const Eigen::Vector3d& point_mm) {
  ANTHESIS_RETURN_IF_ERROR(rig.Validate());
  if (!point_mm.allFinite() || !(point_mm.z() > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "point must be finite and in front of the camera");
  }
  RectifiedObservation o;
  o.left_px = {rig.focal_px * point_mm.x() / point_mm.z() + rig.cx, rig.focal_px * point_mm.y() / point_mm.z() + rig.cy};
  o.disparity_px = rig.focal_px * rig.baseline_mm / point_mm.z();
  return o;
}

Expected<Eigen::Matrix3d> TriangulationCovariance(const RectifiedRig& rig, const Eigen::Vector2d& left_px,
                                                  double disparity_px, const TriangulationErrors& errors) {
  auto point = TriangulateRectified(rig, left_px, disparity_px);
  if (!point.ok()) return point.error();
  if (!(errors.sigma_pixel_px >= 0.0 && errors.sigma_disparity_px >= 0.0 && errors.sigma_baseline_mm >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "error sigmas must be >= 0");
  }
  const double k = rig.baseline_mm / disparity_px;
  Eigen::Matrix3d jacobian;  // columns: d/du, d/dv, d/dd (per px); baseline separately
  jacobian.col(0) = Eigen::Vector3d(k, 0.0, 0.0);
  jacobian.col(1) = Eigen::Vector3d(0.0, k, 0.0);
  jacobian.col(2) = -*point / disparity_px;
  const Eigen::Vector3d variances(errors.sigma_pixel_px * errors.sigma_pixel_px,
                                  errors.sigma_pixel_px * errors.sigma_pixel_px,
                                  errors.sigma_disparity_px * errors.sigma_disparity_px);
  Eigen::Matrix3d covariance = jacobian * variances.asDiagonal() * jacobian.transpose();
  const Eigen::Vector3d d_baseline = *point / rig.baseline_mm;
  covariance += d_baseline * d_baseline.transpose() * errors.sigma_baseline_mm * errors.sigma_baseline_mm;
  return covariance;
}

double DepthSigma(const RectifiedRig& rig, double depth_mm, double sigma_disparity_px) {
  return depth_mm * depth_mm / (rig.focal_px * rig.baseline_mm) * sigma_disparity_px;
}

Status BaselineRequest::Validate() const {
  auto positive = [](double v) { return Finite(v) && v > 0.0; };
  if (!positive(working_distance_mm)) return MakeError(ErrorCode::kInvalidArgument, "working distance must be > 0 mm");
  if (!positive(depth_accuracy_mm)) return MakeError(ErrorCode::kInvalidArgument, "depth accuracy must be > 0 mm");
  if (!positive(disparity_precision_px)) {
    return MakeError(ErrorCode::kInvalidArgument, "disparity precision must be > 0 px");
  }
  if (!positive(focal_px)) return MakeError(ErrorCode::kInvalidArgument, "focal length must be > 0 px");
  if (image_width_px <= 0) return MakeError(ErrorCode::kInvalidArgument, "image width must be > 0 px");
  if (!(Finite(nearest_distance_mm) && nearest_distance_mm >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "nearest distance must be >= 0 mm");
  }
  if (max_disparity_px <= 0) return MakeError(ErrorCode::kInvalidArgument, "max disparity must be > 0 px");
  if (!(Finite(object_width_mm) && object_width_mm >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "object width must be >= 0 mm");
  }
  if (!(Finite(max_baseline_mm) && max_baseline_mm >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "gantry travel limit must be >= 0 mm");
  }
  return Status::Ok();
}

Expected<BaselineChoice> ChooseBaseline(const BaselineRequest& r) {
  ANTHESIS_RETURN_IF_ERROR(r.Validate());
  BaselineChoice c;
  const double z = r.working_distance_mm;
  const double near = r.nearest_distance_mm > 0.0 ? std::min(r.nearest_distance_mm, z) : z;
  c.required_mm = z * z * r.disparity_precision_px / (r.focal_px * r.depth_accuracy_mm);
  // Upper limits: disparity at the near end within the search range; the object whole in both
  // views at the near end (the field of view there is near * width / f wide); gantry travel.
  const double by_disparity = r.max_disparity_px * near / r.focal_px;
  const double by_overlap = near * r.image_width_px / r.focal_px - r.object_width_mm;
  c.max_allowed_mm = by_disparity;
  c.limited_by = "disparity range";
  if (by_overlap < c.max_allowed_mm) {
    c.max_allowed_mm = by_overlap;
    c.limited_by = "view overlap";
  }
  if (r.max_baseline_mm > 0.0 && r.max_baseline_mm < c.max_allowed_mm) {
    c.max_allowed_mm = r.max_baseline_mm;
    c.limited_by = "gantry travel";
  }
  c.feasible = c.max_allowed_mm > 0.0 && c.required_mm <= c.max_allowed_mm;
  c.baseline_mm = c.feasible ? c.required_mm : std::max(c.max_allowed_mm, 0.0);
  const RectifiedRig rig{r.focal_px, 0.0, 0.0, std::max(c.baseline_mm, 1e-9)};
  c.disparity_px = DisparityFromDepth(rig, z);
  c.near_disparity_px = DisparityFromDepth(rig, near);
  c.depth_sigma_mm = DepthSigma(rig, z, r.disparity_precision_px);
  return c;
}

}  // namespace anthesis::vision
