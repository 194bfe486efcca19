#include "vision/flower_locator.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "vision/internal/locator_common.h"
#include "vision/triangulation.h"

// The locator's set-up, options and shared depth passes; the two-view method (paper C) is in
// two_view_locator.cc, the binocular one (paper H) in binocular_locator.cc.
namespace anthesis::vision {

using internal::kNaN3;
using internal::kPi;
using internal::RectifiedRay;

namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

const char* LocateStatusName(LocateStatus status) {
  switch (status) {
    case LocateStatus::kLocated: return "located";
    case LocateStatus::kUnmatched: return "unmatched";
    case LocateStatus::kAmbiguous: return "ambiguous";
    case LocateStatus::kNoDepth: return "no_depth";
  }
  return "no_depth";
}

const char* MatchMethodName(MatchMethod method) {
  switch (method) {
    case MatchMethod::kNone: return "none";
    case MatchMethod::kCentroid: return "centroid";
    case MatchMethod::kDense: return "dense";
    case MatchMethod::kGuided: return "guided";
    case MatchMethod::kPatchTie: return "patch-tie";
  }
  return "none";
}

const char* DetectedInName(DetectedIn views) {
  switch (views) {
    case DetectedIn::kLeft: return "left";
    case DetectedIn::kRight: return "right";
    case DetectedIn::kBoth: return "both";
  }
  return "left";
}

const char* AxisSourceName(AxisSource source) {
  switch (source) {
    case AxisSource::kNone: return "none";
    case AxisSource::kPetalPlane: return "petal_plane";
    case AxisSource::kEllipse: return "ellipse";
    case AxisSource::kMonocular: return "monocular";
    case AxisSource::kFused: return "fused";
  }
  return "none";
}

Status LocatorOptions::Validate() const {
  auto bad = [](const std::string& m) -> Status { return MakeError(ErrorCode::kInvalidArgument, m); };
  ANTHESIS_RETURN_IF_ERROR(detector.Validate());
  ANTHESIS_RETURN_IF_ERROR(disparity.Validate());
  ANTHESIS_RETURN_IF_ERROR(region_depth.Validate());
  ANTHESIS_RETURN_IF_ERROR(guided.Validate());
  if (!(Positive(min_depth_mm) && Positive(max_depth_mm) && max_depth_mm > min_depth_mm)) {
    return bad("working depth range must satisfy 0 < min < max");
  }
  if (!(pistil_radius_fraction > 0.0 && pistil_radius_fraction <= 1.0)) return bad("pistil radius fraction must be in (0, 1]");
  if (!(petal_band_fraction > 0.0 && petal_band_fraction < 1.0)) return bad("petal band fraction must be in (0, 1)");
  if (!(second_view_tolerance >= 0.0 && second_view_gain >= 0.0 && second_view_max_chromaticity_diff >= 0.0)) {
    return bad("second-view colour tolerances must be >= 0");
  }
  if (boundary_px < 0 || min_plane_points < 3 || !(max_plane_rms_mm > 0.0)) return bad("petal plane options out of range");
  if (!(pixel_sigma_px >= 0.0 && baseline_sigma_mm >= 0.0)) return bad("error sigmas must be >= 0");
  if (!(refine_window_px >= 1.0 && refine_window_px <= 256.0)) return bad("refine window must be in 1..256 px");
  if (coarse_window_px < 0 || (coarse_window_px > 0 && coarse_window_px < 2)) {
    return bad("coarse disparity window must be 0 (off) or >= 2 px");
  }
  if (two_view_run_in_px < 0 || two_view_run_in_px > 64) return bad("two-view SGM run-in must be in 0..64 px");
  return Status::Ok();
}

Eigen::Vector3d EllipseGrowthAxis(const RectifiedStereo& stereo, const Eigen::Vector2d& pistil_px,
                                  const Eigen::Vector2d& centre_px, double tilt_deg, double min_arrow_px) {
  if (!std::isfinite(tilt_deg) || !pistil_px.allFinite() || !centre_px.allFinite()) return kNaN3;
  const Eigen::Vector2d a = stereo.LeftToRectified(pistil_px);
  const Eigen::Vector2d b = stereo.LeftToRectified(centre_px);
  const Eigen::Vector3d ray_a = RectifiedRay(stereo, a);
  const Eigen::Vector3d ray_b = RectifiedRay(stereo, b);
  const double theta = tilt_deg * kPi / 180.0;
  Eigen::Vector3d axis = -ray_b;  // facing the camera
  if ((centre_px - pistil_px).norm() >= min_arrow_px) {
    // The arrow in 3D: perpendicular to the viewing ray, pointing from A's ray to B's.
    Eigen::Vector3d t = ray_b / ray_b.z() - ray_a / ray_a.z();
    t -= t.dot(ray_b) * ray_b;
    if (t.norm() > 1e-12) axis = std::cos(theta) * -ray_b + std::sin(theta) * t.normalized();
  } else if (theta > 5.0 * kPi / 180.0) {
    return kNaN3;  // tilted, but which way is unknown
  }
  return stereo.rect_from_left().transpose() * axis.normalized();
}

Expected<PlaneFit> FitPlaneRobust(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return MakeError(ErrorCode::kInvalidArgument, "a plane needs at least 3 points");
  std::vector<double> weights(points.size(), 1.0);
  PlaneFit fit;
  double scale = 0.0;
  for (int iteration = 0; iteration < 6; ++iteration) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double total = 0.0;
    for (size_t i = 0; i < points.size(); ++i) {
      centroid += weights[i] * points[i];
      total += weights[i];
    }
    if (total <= 0.0) return MakeError(ErrorCode::kFailedPrecondition, "plane fit lost every point");
    centroid /= total;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d d = points[i] - centroid;
      scatter += weights[i] * d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    if (eigen.info() != Eigen::Success || eigen.eigenvalues()(1) <= 1e-12 * std::max(1.0, eigen.eigenvalues()(2))) {
      return MakeError(ErrorCode::kFailedPrecondition, "points are collinear: no plane");
    }
    fit.normal = eigen.eigenvectors().col(0);
    fit.centroid = centroid;
    // Tukey weights on the distances, scale from their median absolute value.
    std::vector<double> distances(points.size());
    for (size_t i = 0; i < points.size(); ++i) distances[i] = std::abs(fit.normal.dot(points[i] - centroid));
    std::vector<double> sorted = distances;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    scale = std::max(1.4826 * sorted[sorted.size() / 2], 0.05);
    const double c = 4.685 * scale;
    for (size_t i = 0; i < points.size(); ++i) {
      const double u = distances[i] / c;
      weights[i] = u < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
    }
  }
  double sum = 0.0;
  fit.inliers = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (weights[i] <= 0.0) continue;
    const double d = fit.normal.dot(points[i] - fit.centroid);
    sum += d * d;
    ++fit.inliers;
  }
  fit.rms_mm = fit.inliers > 0 ? std::sqrt(sum / fit.inliers) : 0.0;
  return fit;
}

FlowerLocator::FlowerLocator(const RectifiedStereo& stereo, const LocatorOptions& options, StereoMatcher matcher,
                             StereoMatcher coarse_matcher, StereoMatcher two_view_matcher)
    : stereo_(stereo),
      options_(options),
      matcher_(std::move(matcher)),
      coarse_matcher_(std::move(coarse_matcher)),
      two_view_matcher_(std::move(two_view_matcher)) {}

Expected<FlowerLocator> FlowerLocator::Create(const RectifiedStereo& stereo, const LocatorOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  LocatorOptions o = options;
  // The disparity search covers the working range.
  const double near_disparity = DisparityFromDepth(stereo.rig(), o.min_depth_mm);
  const int width = stereo.image_size().width;
  o.disparity.max_disparity = std::clamp(static_cast<int>(std::ceil(near_disparity)) + 2, 8, std::min(width - 1, 1000));
  o.disparity.min_disparity = std::clamp(static_cast<int>(std::floor(DisparityFromDepth(stereo.rig(), o.max_depth_mm))) - 2,
                                         0, o.disparity.max_disparity - 1);
  o.matching.min_disparity_px = std::max(0.0, DisparityFromDepth(stereo.rig(), o.max_depth_mm) - 2.0);
  o.matching.max_disparity_px = near_disparity + 2.0;
  auto matcher = StereoMatcher::Create(o.disparity);
  if (!matcher.ok()) return matcher.error();
  // Half size: half the disparities; a smaller census window covers the same scene patch.
  DisparityOptions coarse = o.disparity;
  coarse.method = DisparityMethod::kCensus;
  coarse.census_width = 7;
  coarse.census_height = 5;
  coarse.aggregation_window = 5;
  coarse.max_disparity = std::max(2, (o.disparity.max_disparity + 1) / 2 + 1);
  coarse.min_disparity = std::clamp(o.disparity.min_disparity / 2 - 1, 0, coarse.max_disparity - 1);
  auto coarse_matcher = StereoMatcher::Create(coarse);
  if (!coarse_matcher.ok()) return coarse_matcher.error();
  DisparityOptions two_view = o.disparity;
  two_view.sgm_run_in_px = o.two_view_run_in_px;
  auto two_view_matcher = StereoMatcher::Create(two_view);
  if (!two_view_matcher.ok()) return two_view_matcher.error();
  DetectorOptions right_detector = o.detector;
  if (!o.detector.camera) {
    o.detector.camera = stereo.left_camera();
    right_detector.camera = stereo.right_camera();
  }
  FlowerLocator locator(stereo, o, std::move(*matcher), std::move(*coarse_matcher), std::move(*two_view_matcher));
  locator.right_detector_ = right_detector;
  return locator;
}

Status FlowerLocator::MakeGreyPair(const cv::Mat& left, const cv::Mat& right, bool half, GreyPair& grey) {
  try {
    grey.left = left;
    grey.right = right;
    if (left.type() == CV_8UC3) cv::cvtColor(left, grey.left, cv::COLOR_BGR2GRAY);
    if (right.type() == CV_8UC3) cv::cvtColor(right, grey.right, cv::COLOR_BGR2GRAY);
    if (half) {
      cv::resize(grey.left, grey.half_left, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      cv::resize(grey.right, grey.half_right, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("disparity input conversion failed: ") + e.what());
  }
  return Status::Ok();
}

Expected<cv::Mat> FlowerLocator::RoiDisparity(const cv::Mat& left_image, const cv::Mat& right_image, const cv::Mat& labels,
                                              std::vector<DisparityRoi> rois, const std::vector<int>& roi_ids,
                                              const GreyPair* grey, StereoMatcher* fine) {
  StereoMatcher& full_size = fine != nullptr ? *fine : matcher_;
  // Grey once for the (up to three) matcher passes, and a third of the pixels to downsize.
  GreyPair own_grey;
  if (grey == nullptr) {
    ANTHESIS_RETURN_IF_ERROR(MakeGreyPair(left_image, right_image, false, own_grey));
    grey = &own_grey;
  }
  const cv::Mat& left = grey->left;
  const cv::Mat& right = grey->right;
  const int lo = options_.disparity.min_disparity;
  const int hi = options_.disparity.max_disparity;
  const int window = options_.coarse_window_px;
  std::vector<bool> windowed(rois.size(), false);  // the range came from the coarse pass
  std::vector<size_t> open;                         // ROIs without a range
  for (size_t i = 0; i < rois.size(); ++i) {
    if (rois[i].min_disparity < 0 && rois[i].max_disparity < 0) open.push_back(i);
  }
  if (window > 0 && 2 * window < hi - lo && !open.empty()) {
    // Coarse: each region's median disparity on the half-size pair.
    cv::Mat half_left = grey->half_left;
    cv::Mat half_right = grey->half_right;
    cv::Mat half_labels;
    try {
      if (half_left.empty()) cv::resize(left, half_left, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      if (half_right.empty()) cv::resize(right, half_right, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      cv::resize(labels, half_labels, half_left.size(), 0, 0, cv::INTER_NEAREST);
    } catch (const cv::Exception& e) {
      return MakeError(ErrorCode::kInternal, std::string("coarse disparity failed: ") + e.what());
    }
    const cv::Rect half_frame(0, 0, half_left.cols, half_left.rows);
    std::vector<cv::Rect> half_rois;
    std::vector<size_t> half_of;
    for (size_t i : open) {
      const cv::Rect& r = rois[i].rect;
      const cv::Rect h = cv::Rect(r.x / 2, r.y / 2, (r.width + 1) / 2, (r.height + 1) / 2) & half_frame;
      if (h.area() == 0) continue;
      half_rois.push_back(h);
      half_of.push_back(i);
    }
    if (!half_rois.empty()) {
      std::vector<DisparityRoi> half_ranged;
      for (const cv::Rect& h : half_rois) half_ranged.push_back({h, -1, -1});
      cv::Mat coarse(half_left.size(), CV_32FC1);
      FillInvalidDisparity(coarse);
      ANTHESIS_RETURN_IF_ERROR(
          internal::BalancedRoiDisparityInto(coarse_matcher_, half_left, half_right, half_ranged, coarse));
      for (size_t k = 0; k < half_rois.size(); ++k) {
        const cv::Rect& h = half_rois[k];
        const size_t i = half_of[k];
        auto region = RobustRegionDisparity(coarse(h), half_labels(h) == roi_ids[i], options_.region_depth);
        if (!region.ok()) continue;  // searched over the whole range
        const double d = 2.0 * region->disparity_px;
        // 2 * window disparities (d - window + 1 .. d + window): a multiple of the cost rows'
        // vector width, where one more would double the work.
        rois[i].min_disparity = std::clamp(static_cast<int>(std::floor(d)) - window + 1, lo, hi - 2 * window + 1);
        rois[i].max_disparity = rois[i].min_disparity + 2 * window - 1;
        windowed[i] = true;
      }
    }
  }
  cv::Mat disparity(left.size(), CV_32FC1);
  FillInvalidDisparity(disparity);
  ANTHESIS_RETURN_IF_ERROR(internal::BalancedRoiDisparityInto(full_size, left, right, rois, disparity));

  // A region whose disparity sits at its window's edge was given the wrong window (the coarse
  // pass saw something else): search it again over the whole range.
  std::vector<DisparityRoi> again;
  for (size_t i = 0; i < rois.size(); ++i) {
    if (!windowed[i]) continue;
    const DisparityRoi& r = rois[i];
    auto region = RobustRegionDisparity(disparity(r.rect), labels(r.rect) == roi_ids[i], options_.region_depth);
    const bool at_low_edge = region.ok() && region->disparity_px < r.min_disparity + 1.0 && r.min_disparity > lo;
    const bool at_high_edge = region.ok() && region->disparity_px > r.max_disparity - 1.0 && r.max_disparity < hi;
    if (!region.ok() || at_low_edge || at_high_edge) again.push_back({r.rect, -1, -1});
  }
  // Straight into the map: each pixel of these ROIs takes the last one's value, as before when
  // they were computed in a map of their own and copied over in order.
  if (!again.empty()) ANTHESIS_RETURN_IF_ERROR(internal::BalancedRoiDisparityInto(full_size, left, right, again, disparity));
  return disparity;
}

}  // namespace anthesis::vision
