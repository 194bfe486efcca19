#include "vision/flower_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/internal/parallel.h"
#include "vision/triangulation.h"

namespace anthesis::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Context rectified around a flower ROI beyond its disparity range: the census (9x7), SGM
// run-in (16 px) and aggregation windows of the full-size pass, and those of the half-size
// coarse pass (at twice the scale).
constexpr int kRectifyMarginPx = 40;
const Eigen::Vector3d kNaN3 = Eigen::Vector3d::Constant(std::nan(""));

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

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

// Stamen pixels labelled by flower (CV_16UC1): the detector's stamen mask inside each flower's
// outline, or a small disc around the feature point when there is no mask.
cv::Mat StamenLabels(const DetectionResult& d, cv::Size size) {
  cv::Mat labels = LabelImage(d, size);
  if (d.stamen_mask.empty() || d.stamen_mask.size() != size) {
    cv::Mat discs(size, CV_16UC1, cv::Scalar(0));
    for (const FlowerDetection& f : d.flowers) {
      const cv::Point2d c = f.stamen_centroid ? *f.stamen_centroid : f.pistil;
      const int r = std::max(3, static_cast<int>(std::sqrt(std::max(f.stamen_area_px, 1) / kPi)));
      cv::circle(discs, cv::Point(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y))), r,
                 cv::Scalar(f.id), cv::FILLED);
    }
    return discs;
  }
  labels.setTo(0, d.stamen_mask == 0);
  return labels;
}

// The label most common in a (2r+1)^2 neighbourhood of p (0 = none).
int LabelNear(const cv::Mat& labels, const Eigen::Vector2d& p, int r) {
  const int cx = static_cast<int>(std::lround(p.x()));
  const int cy = static_cast<int>(std::lround(p.y()));
  std::map<int, int> votes;
  for (int y = cy - r; y <= cy + r; ++y) {
    for (int x = cx - r; x <= cx + r; ++x) {
      if (x < 0 || y < 0 || x >= labels.cols || y >= labels.rows) continue;
      const int v = labels.at<uint16_t>(y, x);
      if (v != 0) ++votes[v];
    }
  }
  int best = 0;
  int best_votes = 0;
  for (const auto& [v, n] : votes) {
    if (n > best_votes) {
      best = v;
      best_votes = n;
    }
  }
  return best;
}

// How the mask's pixels with a valid disparity compare with the second rectified view at
// (x - d, y): their mean colours. Means, not single pixels: a dark pistil core is as dark as a
// shaded leaf pixel by pixel, but the region's mix of ring and core is not.
struct SecondViewColour {
  int pixels = 0;                 // pixels compared
  double brightness_diff = 0.0;   // |mean grey level, first - second|
  double brightness = 0.0;        // the brighter of the two means
  double chromaticity_diff = 0.0; // L1 distance of the means' chromaticities (channel / sum)
};

SecondViewColour CompareWithSecondView(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity,
                                       const cv::Rect& roi, const cv::Mat& mask) {
  const int channels = left.channels();
  double sum_left[3] = {0.0, 0.0, 0.0};
  double sum_right[3] = {0.0, 0.0, 0.0};
  SecondViewColour out;
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const float* d = disparity.ptr<float>(roi.y + y) + roi.x;
    const uint8_t* l = left.ptr<uint8_t>(roi.y + y);
    const uint8_t* r = right.ptr<uint8_t>(roi.y + y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] == 0 || !std::isfinite(d[x])) continue;
      const int xl = roi.x + x;
      const int xr = static_cast<int>(std::lround(xl - d[x]));
      if (xr < 0 || xr >= right.cols) continue;
      ++out.pixels;
      for (int c = 0; c < channels; ++c) {
        sum_left[c] += l[xl * channels + c];
        sum_right[c] += r[xr * channels + c];
      }
    }
  }
  if (out.pixels == 0) return out;
  double total_left = 0.0;
  double total_right = 0.0;
  for (int c = 0; c < channels; ++c) {
    total_left += sum_left[c];
    total_right += sum_right[c];
  }
  const double grey_left = total_left / (out.pixels * channels);
  const double grey_right = total_right / (out.pixels * channels);
  out.brightness_diff = std::abs(grey_left - grey_right);
  out.brightness = std::max(grey_left, grey_right);
  if (channels > 1 && total_left > 0.0 && total_right > 0.0) {
    for (int c = 0; c < channels; ++c) out.chromaticity_diff += std::abs(sum_left[c] / total_left - sum_right[c] / total_right);
  }
  return out;
}

// The detection whose own stamen lies at p: the stamen label there, when p is near that
// detection's feature point (a detection's outline may take in a neighbour's stamen, which
// is then another flower). 0: none.
int OwnStamenAt(const cv::Mat& stamen_labels, const Eigen::Vector2d& p, const std::vector<StereoFeature>& features,
                const std::vector<int>& feature_detection, const DetectionResult& detections) {
  const int id = LabelNear(stamen_labels, p, 2);
  if (id == 0) return 0;
  for (size_t k = 0; k < features.size(); ++k) {
    if (detections.flowers[feature_detection[k]].id != id) continue;
    const double radius = features[k].area_px > 0.0 ? std::sqrt(features[k].area_px / kPi) : 4.0;
    return (features[k].centroid_px - p).norm() <= std::max(6.0, 1.5 * radius) ? id : 0;
  }
  return id;  // a detection without a feature point: its stamen all the same
}

// Guided matching searches only for stamens of at least this many pixels: a few stamen pixels
// peeking past a leaf give a patch of mostly leaf, which matches the leaf.
constexpr int kMinGuidedStamenPx = 20;

// Share of the pixels labelled `id` in the reference view whose colour in the other view at
// x + shift_px (same row, +-1 px) looks alike: 3x3 means (against sensor noise), grey level
// and chromaticity within the second-view tolerances. Most of a stamen half hidden in one
// view still agrees; a stamen landing on petals or leaves does not. 0 when nothing is compared.
double ColourAgreement(const cv::Mat& reference, const cv::Mat& other, const cv::Mat& labels, int id, double shift_px,
                       const LocatorOptions& o) {
  if (reference.type() != CV_8UC3 || other.type() != CV_8UC3) return 0.0;
  auto mean3x3 = [](const cv::Mat& image, int x, int y, double out[3]) {
    out[0] = out[1] = out[2] = 0.0;
    for (int dy = -1; dy <= 1; ++dy) {
      const cv::Vec3b* row = image.ptr<cv::Vec3b>(y + dy);
      for (int dx = -1; dx <= 1; ++dx) {
        for (int c = 0; c < 3; ++c) out[c] += row[x + dx][c] / 9.0;
      }
    }
  };
  auto alike = [&](const double a[3], const double b[3]) {
    const double sa = a[0] + a[1] + a[2];
    const double sb = b[0] + b[1] + b[2];
    if (std::abs(sa - sb) / 3.0 > o.second_view_tolerance + o.second_view_gain * std::max(sa, sb) / 3.0) return false;
    double chroma = 0.0;
    if (sa > 0.0 && sb > 0.0) {
      for (int c = 0; c < 3; ++c) chroma += std::abs(a[c] / sa - b[c] / sb);
    }
    return chroma <= o.second_view_max_chromaticity_diff;
  };
  const int shift = static_cast<int>(std::lround(shift_px));
  int compared = 0;
  int agreeing = 0;
  for (int y = 1; y + 1 < labels.rows; ++y) {
    const uint16_t* l = labels.ptr<uint16_t>(y);
    for (int x = 1; x + 1 < labels.cols; ++x) {
      if (l[x] != id) continue;
      const int xo = x + shift;
      if (xo < 2 || xo + 2 >= other.cols) continue;
      ++compared;
      double a[3];
      mean3x3(reference, x, y, a);
      for (int dx = -1; dx <= 1; ++dx) {
        double b[3];
        mean3x3(other, xo + dx, y, b);
        if (alike(a, b)) {
          ++agreeing;
          break;
        }
      }
    }
  }
  return compared >= kMinGuidedStamenPx / 2 ? static_cast<double>(agreeing) / compared : 0.0;
}
constexpr double kMinColourAgreement = 0.5;  // most of the stamen must agree

// The detector's monocular growth axis (camera frame) and its expected error (rad): the
// image direction's error scaled by sin(tilt), and the tilt's from the outline's axis ratio
// (its noise grows with the outline's asymmetry; d tilt = d(b/a) / sin(tilt)).
struct MonocularAxis {
  Eigen::Vector3d axis = Eigen::Vector3d::Constant(std::nan(""));
  double sigma_rad = std::nan("");
};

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

// Weighted mean of two unit axes by 1 / sigma^2 (sigmas in rad); when they are more than
// 45 deg apart one of them is wrong: the one with the smaller error is kept.
Eigen::Vector3d FuseAxes(const Eigen::Vector3d& a, double sigma_a, const Eigen::Vector3d& b, double sigma_b,
                         double* sigma) {
  if (a.dot(b) < std::cos(kPi / 4.0)) {
    *sigma = std::min(sigma_a, sigma_b);
    return sigma_a <= sigma_b ? a : b;
  }
  const double wa = 1.0 / (sigma_a * sigma_a);
  const double wb = 1.0 / (sigma_b * sigma_b);
  *sigma = 1.0 / std::sqrt(wa + wb);
  return (wa * a + wb * b).normalized();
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
  if (coarse_window_px < 0 || (coarse_window_px > 0 && coarse_window_px < 2)) {
    return bad("coarse disparity window must be 0 (off) or >= 2 px");
  }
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
                             StereoMatcher coarse_matcher)
    : stereo_(stereo),
      options_(options),
      matcher_(std::move(matcher)),
      coarse_matcher_(std::move(coarse_matcher)) {}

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
  DetectorOptions right_detector = o.detector;
  if (!o.detector.camera) {
    o.detector.camera = stereo.left_camera();
    right_detector.camera = stereo.right_camera();
  }
  FlowerLocator locator(stereo, o, std::move(*matcher), std::move(*coarse_matcher));
  locator.right_detector_ = right_detector;
  return locator;
}

Expected<LocateResult> FlowerLocator::LocateTwoView(const cv::Mat& first, const cv::Mat& second) {
  Stopwatch watch;
  auto detections = DetectFlowers(first, options_.detector);
  if (!detections.ok()) return detections.error();
  const double detect_ms = watch.ElapsedMs();
  auto result = LocateTwoView(first, second, *detections);
  if (!result.ok()) return result;
  result->timings.detect_ms = detect_ms;
  result->timings.total_ms += detect_ms;
  return result;
}

Expected<LocateResult> FlowerLocator::LocateTwoView(const cv::Mat& first, const cv::Mat& second,
                                                    const DetectionResult& detections) {
  Stopwatch total;
  LocateResult result;
  Stopwatch stage;
  // ROIs: each flower's rectified outline, with room for the pistil disc.
  const cv::Rect frame(cv::Point(0, 0), stereo_.image_size());
  std::vector<cv::Rect> rois;
  std::vector<int> roi_of(detections.flowers.size(), -1);
  for (size_t i = 0; i < detections.flowers.size(); ++i) {
    const FlowerDetection& f = detections.flowers[i];
    std::vector<cv::Point2f> corners;
    for (const cv::Point& p : f.contour) {
      const Eigen::Vector2d r = stereo_.LeftToRectified(Eigen::Vector2d(p.x, p.y));
      if (r.allFinite()) corners.emplace_back(static_cast<float>(r.x()), static_cast<float>(r.y()));
    }
    if (corners.empty()) continue;
    const cv::Rect roi = (cv::boundingRect(corners) + cv::Size(8, 8) - cv::Point(4, 4)) & frame;
    if (roi.area() == 0) continue;
    roi_of[i] = static_cast<int>(rois.size());
    rois.push_back(roi);
  }
  // Only what the matchers read is rectified: each ROI with the context of the census and SGM
  // windows around it and the whole disparity range to its left, in both views.
  std::vector<cv::Rect> needed;
  for (const cv::Rect& r : rois) {
    needed.push_back(cv::Rect(r.x - options_.disparity.max_disparity - kRectifyMarginPx, r.y - kRectifyMarginPx,
                              r.width + options_.disparity.max_disparity + 2 * kRectifyMarginPx,
                              r.height + 2 * kRectifyMarginPx));
  }
  cv::Mat left;
  cv::Mat right;
  ANTHESIS_RETURN_IF_ERROR(stereo_.RectifyRegions(first, second, needed, left, right));
  const cv::Mat labels = stereo_.RectifyLeftMaskRegions(LabelImage(detections, first.size()), rois);
  result.timings.rectify_ms = stage.ElapsedMs();

  stage.Restart();
  if (!rois.empty()) {
    std::vector<int> roi_ids(rois.size(), 0);
    for (size_t i = 0; i < detections.flowers.size(); ++i) {
      if (roi_of[i] >= 0) roi_ids[roi_of[i]] = detections.flowers[i].id;
    }
    std::vector<DisparityRoi> open;
    for (const cv::Rect& r : rois) open.push_back({r, -1, -1});
    auto d = RoiDisparity(left, right, labels, open, roi_ids);
    if (!d.ok()) return d.error();
    result.rectified_disparity = *d;
  } else {
    result.rectified_disparity = cv::Mat(left.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  }
  result.timings.disparity_ms = stage.ElapsedMs();

  stage.Restart();
  const cv::Mat& disparity = result.rectified_disparity;
  for (size_t i = 0; i < detections.flowers.size(); ++i) {
    const FlowerDetection& f = detections.flowers[i];
    LocatedFlower out = FromDetection(f);
    if (roi_of[i] < 0) {
      out.reason = "flower outside the rectified view";
      result.flowers.push_back(out);
      continue;
    }
    const cv::Rect roi = rois[roi_of[i]];
    const cv::Mat own = labels(roi) == f.id;
    // The pistil region: a disc around A (or B when no pistil was found), inside the flower.
    const Eigen::Vector2d a_px = f.pistil_found ? out.pistil_px : out.centre_px;
    const Eigen::Vector2d a = stereo_.LeftToRectified(a_px);
    const double radius = std::clamp(options_.pistil_radius_fraction * f.ellipse.semi_minor_px, 3.0, 15.0);
    cv::Mat disc(roi.size(), CV_8UC1, cv::Scalar(0));
    cv::circle(disc, cv::Point(static_cast<int>(std::lround(a.x())) - roi.x, static_cast<int>(std::lround(a.y())) - roi.y),
               static_cast<int>(std::lround(radius)), cv::Scalar(255), cv::FILLED);
    disc &= own;
    auto region = RobustRegionDisparity(disparity(roi), disc, options_.region_depth);
    if (!region.ok()) {
      out.reason = "no depth at the pistil: " + region.error().message;
      result.flowers.push_back(out);
      continue;
    }
    // A depth at the end of the search range is the range's, not the flower's: it is nearer or
    // farther than the working range, or the second view does not see it.
    const double lo = options_.disparity.min_disparity;
    const double hi = options_.disparity.max_disparity;
    if (region->disparity_px < lo + 1.0 || region->disparity_px > hi - 1.0) {
      out.reason = "disparity at the limit of the search range (outside the working depths, or not seen in "
                   "the second view)";
      result.flowers.push_back(out);
      continue;
    }
    if (options_.second_view_check) {
      const SecondViewColour c = CompareWithSecondView(left, right, disparity, roi, disc);
      const bool brightness_ok =
          c.brightness_diff <= options_.second_view_tolerance + options_.second_view_gain * c.brightness;
      if (c.pixels > 0 && (!brightness_ok || c.chromaticity_diff > options_.second_view_max_chromaticity_diff)) {
        char what[160];
        std::snprintf(what, sizeof what,
                      "pistil hidden in the second view (its colour there differs: %.0f grey levels, chromaticity %.2f)",
                      c.brightness_diff, c.chromaticity_diff);
        out.reason = what;
        result.flowers.push_back(out);
        continue;
      }
    }
    auto pistil = stereo_.RectifiedToLeft(a, region->disparity_px);
    if (!pistil.ok()) {
      out.reason = "no depth at the pistil: " + pistil.error().message;
      result.flowers.push_back(out);
      continue;
    }
    out.status = LocateStatus::kLocated;
    out.pistil_mm = *pistil;
    out.disparity_px = region->disparity_px;
    out.disparity_sigma_px = region->sigma_px;
    out.disparity_pixels = region->inliers;
    out.pistil_covariance_mm2 = CovarianceInLeft(stereo_, a, region->disparity_px, options_.pixel_sigma_px,
                                                 region->sigma_px, options_.baseline_sigma_mm);
    out.depth_sigma_mm = std::sqrt(out.pistil_covariance_mm2(2, 2));

    // Growth axis: plane through the outer petal band, which lies near the petal-tip ring
    // whatever part of the flower is hidden.
    const double flower_radius = std::sqrt(static_cast<double>(cv::countNonZero(own)) / kPi);
    const int band = std::max(2, static_cast<int>(std::lround(options_.petal_band_fraction * flower_radius)));
    cv::Mat outer;
    cv::Mat inner;
    cv::erode(own, outer, cv::Mat(), cv::Point(-1, -1), options_.boundary_px);
    cv::erode(outer, inner, cv::Mat(), cv::Point(-1, -1), band);
    const cv::Mat band_mask = outer & ~inner;
    std::vector<Eigen::Vector3d> points;
    const cv::Mat d_roi = disparity(roi);
    const int step = std::max(1, static_cast<int>(std::sqrt(cv::countNonZero(band_mask) / 600.0)));
    for (int y = 0; y < band_mask.rows; y += step) {
      for (int x = 0; x < band_mask.cols; x += step) {
        if (band_mask.at<uint8_t>(y, x) == 0) continue;
        const float dv = d_roi.at<float>(y, x);
        if (!std::isfinite(dv) || dv <= 0.0f) continue;
        auto p = stereo_.RectifiedToLeft(Eigen::Vector2d(roi.x + x, roi.y + y), dv);
        if (p.ok()) points.push_back(*p);
      }
    }
    Eigen::Vector3d axis = kNaN3;
    double axis_sigma = std::nan("");
    if (static_cast<int>(points.size()) >= options_.min_plane_points) {
      auto plane = FitPlaneRobust(points);
      if (plane.ok() && plane->rms_mm <= options_.max_plane_rms_mm) {
        axis = plane->normal;
        if (axis.dot(-plane->centroid) < 0.0) axis = -axis;  // the side the camera sees
        out.axis_source = AxisSource::kPetalPlane;
        // Normal error ~ sqrt(2) rms / (R sqrt(N)) for N points on a ring of radius R, with
        // neighbouring disparities sharing their matching window (as for the pistil depth).
        const double radius_mm = flower_radius * out.pistil_mm.z() / stereo_.rig().focal_px;
        const double independent = std::max(1.0, plane->inliers * step * step / options_.region_depth.correlated_pixels);
        axis_sigma = std::sqrt(2.0) * std::max(plane->rms_mm, 0.1) / (std::max(radius_mm, 1.0) * std::sqrt(independent));
      }
    }
    const MonocularAxis mono = MonocularAxisOf(f, options_.detector.growth);
    if (options_.axis_mode != AxisMode::kStereo && mono.axis.allFinite()) {
      if (options_.axis_mode == AxisMode::kFused && axis.allFinite()) {
        axis = FuseAxes(axis, axis_sigma, mono.axis, mono.sigma_rad, &axis_sigma);
        out.axis_source = AxisSource::kFused;
      } else {
        axis = mono.axis;
        axis_sigma = mono.sigma_rad;
        out.axis_source = AxisSource::kMonocular;
      }
    }
    if (axis.allFinite()) out.axis_sigma_deg = axis_sigma * 180.0 / kPi;
    if (!axis.allFinite()) {
      axis = EllipseGrowthAxis(stereo_, out.pistil_px, out.centre_px, f.tilt_deg);
      if (axis.allFinite()) out.axis_source = AxisSource::kEllipse;
    }
    if (axis.allFinite()) {
      out.growth_axis = axis;
      out.tilt_deg = TiltDeg(out.pistil_mm, axis);
      const Eigen::Vector3d ray_b = stereo_.rect_from_left().transpose() *
                                    RectifiedRay(stereo_, stereo_.LeftToRectified(out.centre_px));
      out.centre_mm = NearestOnAxis(out.pistil_mm, axis, ray_b);
    }
    result.flowers.push_back(out);
  }
  result.timings.locate_ms = stage.ElapsedMs();
  for (const LocatedFlower& f : result.flowers) result.matched += f.status == LocateStatus::kLocated ? 1 : 0;
  result.timings.total_ms = total.ElapsedMs();
  return result;
}

Expected<cv::Mat> FlowerLocator::RoiDisparity(const cv::Mat& left_image, const cv::Mat& right_image, const cv::Mat& labels,
                                              std::vector<DisparityRoi> rois, const std::vector<int>& roi_ids) {
  // Grey once for the (up to three) matcher passes, and a third of the pixels to downsize.
  cv::Mat left = left_image;
  cv::Mat right = right_image;
  try {
    if (left_image.type() == CV_8UC3) cv::cvtColor(left_image, left, cv::COLOR_BGR2GRAY);
    if (right_image.type() == CV_8UC3) cv::cvtColor(right_image, right, cv::COLOR_BGR2GRAY);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("disparity input conversion failed: ") + e.what());
  }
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
    cv::Mat half_left;
    cv::Mat half_right;
    cv::Mat half_labels;
    try {
      cv::resize(left, half_left, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      cv::resize(right, half_right, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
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
      auto coarse = coarse_matcher_.ComputeInRois(half_left, half_right, half_rois);
      if (!coarse.ok()) return coarse.error();
      for (size_t k = 0; k < half_rois.size(); ++k) {
        const cv::Rect& h = half_rois[k];
        const size_t i = half_of[k];
        auto region = RobustRegionDisparity(coarse->disparity(h), half_labels(h) == roi_ids[i], options_.region_depth);
        if (!region.ok()) continue;  // searched over the whole range
        const double d = 2.0 * region->disparity_px;
        rois[i].min_disparity = std::clamp(static_cast<int>(std::floor(d)) - window, lo, hi - 2 * window);
        rois[i].max_disparity = rois[i].min_disparity + 2 * window;
        windowed[i] = true;
      }
    }
  }
  auto fine = matcher_.ComputeInRois(left, right, rois);
  if (!fine.ok()) return fine.error();
  cv::Mat disparity = fine->disparity;

  // A region whose disparity sits at its window's edge was given the wrong window (the coarse
  // pass saw something else): search it again over the whole range.
  std::vector<cv::Rect> again;
  for (size_t i = 0; i < rois.size(); ++i) {
    if (!windowed[i]) continue;
    const DisparityRoi& r = rois[i];
    auto region = RobustRegionDisparity(disparity(r.rect), labels(r.rect) == roi_ids[i], options_.region_depth);
    const bool at_low_edge = region.ok() && region->disparity_px < r.min_disparity + 1.0 && r.min_disparity > lo;
    const bool at_high_edge = region.ok() && region->disparity_px > r.max_disparity - 1.0 && r.max_disparity < hi;
    if (!region.ok() || at_low_edge || at_high_edge) again.push_back(r.rect);
  }
  if (!again.empty()) {
    auto full = matcher_.ComputeInRois(left, right, again);
    if (!full.ok()) return full.error();
    for (const cv::Rect& r : again) full->disparity(r).copyTo(disparity(r));
  }
  return disparity;
}

Expected<PairDetections> DetectFlowersInPair(const cv::Mat& left, const cv::Mat& right,
                                             const DetectorOptions& left_options, const DetectorOptions& right_options) {
  std::optional<Expected<DetectionResult>> found[2];
  internal::RunWorkers(2, [&](int view) {
    found[view] = view == 0 ? DetectFlowers(left, left_options) : DetectFlowers(right, right_options);
  });
  for (const auto& f : found) {
    if (!f->ok()) return f->error();
  }
  return PairDetections{std::move(**found[0]), std::move(**found[1])};
}

Expected<LocateResult> FlowerLocator::LocateBinocular(const cv::Mat& left, const cv::Mat& right) {
  Stopwatch watch;
  auto detections = DetectFlowersInPair(left, right, options_.detector, right_detector_);
  if (!detections.ok()) return detections.error();
  const double detect_ms = watch.ElapsedMs();
  auto result = LocateBinocular(left, right, detections->left, detections->right);
  if (!result.ok()) return result;
  result->timings.detect_ms = detect_ms;
  result->timings.total_ms += detect_ms;
  return result;
}

Expected<LocateResult> FlowerLocator::LocateBinocular(const cv::Mat& left, const cv::Mat& right,
                                                      const DetectionResult& left_detections,
                                                      const DetectionResult& right_detections) {
  Stopwatch total;
  LocateResult result;
  result.right_detections = static_cast<int>(right_detections.flowers.size());
  const cv::Size size(stereo_.image_size());
  if (left.empty() || right.empty() || left.size() != right.size()) {
    return MakeError(ErrorCode::kInvalidArgument, "left and right images must be non-empty and of one size");
  }
  // Feature points: the stamen centroid (chrysanthemum) or the pistil, in rectified pixels.
  auto feature = [](const FlowerDetection& f, Eigen::Vector2d& px, double& area) {
    if (f.stamen_centroid) {
      px = Eigen::Vector2d(f.stamen_centroid->x, f.stamen_centroid->y);
      area = f.stamen_area_px;
      return true;
    }
    if (f.pistil_found) {
      px = Eigen::Vector2d(f.pistil.x, f.pistil.y);
      area = 0.0;
      return true;
    }
    return false;
  };
  Stopwatch stage;
  std::vector<StereoFeature> lf;
  std::vector<int> lf_of;  // feature -> left detection index
  std::vector<Eigen::Vector2d> left_feature_px(left_detections.flowers.size(), Eigen::Vector2d::Constant(std::nan("")));
  for (size_t i = 0; i < left_detections.flowers.size(); ++i) {
    Eigen::Vector2d px;
    double area = 0.0;
    if (!feature(left_detections.flowers[i], px, area)) continue;
    left_feature_px[i] = px;
    lf.push_back({stereo_.LeftToRectified(px), area});
    lf_of.push_back(static_cast<int>(i));
  }
  std::vector<StereoFeature> rf;
  std::vector<int> rf_of;
  std::vector<Eigen::Vector2d> right_feature_px(right_detections.flowers.size(), Eigen::Vector2d::Constant(std::nan("")));
  for (size_t j = 0; j < right_detections.flowers.size(); ++j) {
    Eigen::Vector2d px;
    double area = 0.0;
    if (!feature(right_detections.flowers[j], px, area)) continue;
    right_feature_px[j] = px;
    rf.push_back({stereo_.RightToRectified(px), area});
    rf_of.push_back(static_cast<int>(j));
  }
  result.timings.rectify_ms = stage.ElapsedMs();
  stage.Restart();
  auto matches = MatchStereoFeatures(lf, rf, options_.matching);
  if (!matches.ok()) return matches.error();

  // Per left feature: the right feature and the disparity to triangulate with.
  std::vector<int> final_right(lf.size(), -1);
  std::vector<double> final_disparity(lf.size(), std::nan(""));
  std::vector<bool> dense(lf.size(), false);
  std::vector<double> dense_sigma(lf.size(), std::nan(""));
  for (size_t k = 0; k < lf.size(); ++k) {
    if (matches->left[k].status == MatchStatus::kMatched) {
      final_right[k] = matches->left[k].right;
      final_disparity[k] = matches->left[k].disparity_px;
    }
  }
  std::vector<MatchMethod> method(lf.size(), MatchMethod::kNone);
  for (size_t k = 0; k < lf.size(); ++k) {
    if (final_right[k] >= 0) method[k] = MatchMethod::kCentroid;
  }
  cv::Mat left_rect;
  cv::Mat right_rect;
  struct DenseGuess {
    double disparity_px = std::nan("");
    double sigma_px = std::nan("");
  };
  std::vector<std::optional<DenseGuess>> left_dense(lf.size());  // unmatched stamens' dense disparity
  if (options_.refine_with_disparity && !lf.empty()) {
    ANTHESIS_RETURN_IF_ERROR(stereo_.Rectify(left, right, left_rect, right_rect));
    const cv::Mat left_labels = stereo_.RectifyLeftMask(StamenLabels(left_detections, left.size()));
    const cv::Mat right_labels = stereo_.RectifyRightMask(StamenLabels(right_detections, right.size()));
    const cv::Rect frame(0, 0, left_rect.cols, left_rect.rows);
    std::vector<DisparityRoi> rois;
    std::vector<int> roi_feature;
    for (size_t k = 0; k < lf.size(); ++k) {
      const int id = left_detections.flowers[lf_of[k]].id;
      // The stamen's rectified pixels near its centroid.
      const cv::Point c(static_cast<int>(std::lround(lf[k].centroid_px.x())), static_cast<int>(std::lround(lf[k].centroid_px.y())));
      const cv::Rect search = cv::Rect(c.x - 60, c.y - 60, 121, 121) & frame;
      if (search.empty()) continue;
      const cv::Mat own = left_labels(search) == id;
      if (cv::countNonZero(own) < 3) continue;
      const cv::Rect box = cv::boundingRect(own) + search.tl();
      DisparityRoi roi{box, -1, -1};
      if (final_right[k] >= 0) {
        roi.min_disparity = std::max(0, static_cast<int>(std::floor(final_disparity[k] - options_.refine_window_px)));
        roi.max_disparity = static_cast<int>(std::ceil(final_disparity[k] + options_.refine_window_px));
      }
      if (roi.max_disparity >= 0 && roi.max_disparity <= std::max(roi.min_disparity, options_.disparity.min_disparity)) continue;
      rois.push_back(roi);
      roi_feature.push_back(static_cast<int>(k));
    }
    if (!rois.empty()) {
      std::vector<int> roi_ids;
      for (int k : roi_feature) roi_ids.push_back(left_detections.flowers[lf_of[k]].id);
      auto d = RoiDisparity(left_rect, right_rect, left_labels, rois, roi_ids);
      if (!d.ok()) return d.error();
      std::vector<bool> right_taken(rf.size(), false);
      for (int j : final_right) {
        if (j >= 0) right_taken[j] = true;
      }
      std::map<int, int> right_feature_of_id;
      for (size_t j = 0; j < rf_of.size(); ++j) right_feature_of_id[right_detections.flowers[rf_of[j]].id] = static_cast<int>(j);
      for (size_t r = 0; r < rois.size(); ++r) {
        const int k = roi_feature[r];
        const int id = left_detections.flowers[lf_of[k]].id;
        const cv::Rect& box = rois[r].rect;
        auto region = RobustRegionDisparity((*d)(box), left_labels(box) == id, options_.region_depth);
        if (!region.ok()) continue;
        if (final_right[k] >= 0) {
          final_disparity[k] = region->disparity_px;  // the window was around the centroid match
          dense[k] = true;
          dense_sigma[k] = region->sigma_px;
          continue;
        }
        // Where does the stamen land in the right view? A right stamen there is its partner.
        const Eigen::Vector2d landing = lf[k].centroid_px - Eigen::Vector2d(region->disparity_px, 0.0);
        const int right_id = LabelNear(right_labels, landing, 2);
        const auto it = right_feature_of_id.find(right_id);
        if (right_id == 0 && region->disparity_px > options_.disparity.min_disparity + 1.0 &&
            region->disparity_px < options_.disparity.max_disparity - 1.0) {
          left_dense[k] = DenseGuess{region->disparity_px, region->sigma_px};  // for guided matching
        }
        if (right_id == 0 || it == right_feature_of_id.end() || right_taken[it->second]) continue;
        final_right[k] = it->second;
        right_taken[it->second] = true;
        final_disparity[k] = region->disparity_px;
        dense[k] = true;
        dense_sigma[k] = region->sigma_px;
        method[k] = MatchMethod::kDense;
      }
    }
  }

  // Guided matching: the flowers only one view's detector found, searched for along their
  // epipolar lines in the other view: by their patch (NCC), or where that fails (the other
  // view sees part of the stamen only) by the dense disparity of their stamen, when most of
  // its pixels look alike in the other view there.
  std::vector<GuidedMatch> left_guided(lf.size());   // reason empty: not tried
  std::vector<bool> left_guided_ok(lf.size(), false);
  std::vector<int> left_guided_right_id(lf.size(), -1);  // the right detection it landed on
  struct RightGuided {
    int feature = -1;  // right feature searched for
    GuidedMatch match;
  };
  std::vector<RightGuided> right_guided;
  if (options_.guided_matching && !(lf.empty() && rf.empty())) {
    if (left_rect.empty()) ANTHESIS_RETURN_IF_ERROR(stereo_.Rectify(left, right, left_rect, right_rect));
    // A landing on a right stamen is a landing on that detection (outlines overlap where
    // flowers do: the stamen says whose it is).
    const cv::Mat left_stamens = stereo_.RectifyLeftMask(StamenLabels(left_detections, left.size()));
    const cv::Mat right_stamens = stereo_.RectifyRightMask(StamenLabels(right_detections, right.size()));
    const double lo = options_.matching.min_disparity_px;
    const double hi = options_.matching.max_disparity_px;
    auto radius_of = [](const FlowerDetection& f, double area) {
      if (area > 0.0) return std::sqrt(area / kPi);
      return std::clamp(0.25 * f.ellipse.semi_minor_px, 3.0, 15.0);
    };
    // Decides a guided match from the patch search and the dense disparity (if any) of the
    // stamen with label `id` in `stamens` (the searched-for view), shift sign: the other
    // view's x = x + sign * d.
    auto decide = [&](GuidedMatch g, const std::optional<DenseGuess>& dense_guess, const cv::Mat& reference,
                      const cv::Mat& other, const cv::Mat& stamens, int id, const Eigen::Vector2d& point, double sign) {
      if (g.status == MatchStatus::kMatched && dense_guess && std::abs(dense_guess->disparity_px - g.disparity_px) > 3.0) {
        g.status = MatchStatus::kAmbiguous;
        char text[128];
        std::snprintf(text, sizeof text, "its patch (d %.1f px) and its dense disparity (%.1f px) disagree", g.disparity_px,
                      dense_guess->disparity_px);
        g.reason = text;
        return g;
      }
      if (g.status == MatchStatus::kAmbiguous) return g;
      const bool by_patch = g.status == MatchStatus::kMatched;
      if (!by_patch && !dense_guess) return g;
      const double disparity = by_patch ? g.disparity_px : dense_guess->disparity_px;
      const Eigen::Vector2d landing = by_patch ? g.other_px : Eigen::Vector2d(point + Eigen::Vector2d(sign * disparity, 0.0));
      // The partner must lie in the other view, and most of the stamen must look alike there
      // (a patch of petals or leaves may match, the stamen's colour tells).
      const double margin = options_.guided.min_half_patch_px;
      const bool inside = landing.x() >= margin && landing.x() <= other.cols - 1 - margin;
      const double agreement = inside ? ColourAgreement(reference, other, stamens, id, sign * disparity, options_) : 0.0;
      if (!inside || agreement < kMinColourAgreement) {
        char text[128];
        std::snprintf(text, sizeof text, "%s at d %.1f px: %s", by_patch ? "its patch match" : "its dense disparity",
                      disparity, inside ? "its stamen does not look alike there" : "outside the other view");
        g.status = MatchStatus::kUnmatched;
        g.reason += (g.reason.empty() ? "" : "; ") + std::string(text);
        return g;
      }
      g.status = MatchStatus::kMatched;
      g.reason.clear();
      g.disparity_px = disparity;
      g.other_px = landing;
      return g;
    };
    std::vector<bool> right_taken(rf.size(), false);
    for (int j : final_right) {
      if (j >= 0) right_taken[j] = true;
    }
    std::map<int, int> right_feature_of_id;
    for (size_t j = 0; j < rf_of.size(); ++j) right_feature_of_id[right_detections.flowers[rf_of[j]].id] = static_cast<int>(j);
    std::vector<int> landed_feature(lf.size(), -1);
    for (size_t k = 0; k < lf.size(); ++k) {
      if (final_right[k] >= 0 || matches->left[k].status != MatchStatus::kUnmatched) continue;
      if (lf[k].area_px > 0.0 && lf[k].area_px < kMinGuidedStamenPx) {
        left_guided[k].reason = "too small a stamen to search for";
        continue;
      }
      const FlowerDetection& f = left_detections.flowers[lf_of[k]];
      auto g = GuidedEpipolarMatch(left_rect, right_rect, lf[k].centroid_px, radius_of(f, lf[k].area_px), lo, hi,
                                   EpipolarDirection::kLeftToRight, options_.guided);
      if (!g.ok()) return g.error();
      left_guided[k] = decide(*g, left_dense[k], left_rect, right_rect, left_stamens, f.id, lf[k].centroid_px, -1.0);
      if (left_guided[k].status != MatchStatus::kMatched) continue;
      const int id_there = OwnStamenAt(right_stamens, left_guided[k].other_px, rf, rf_of, right_detections);
      if (id_there != 0) {
        const auto it = right_feature_of_id.find(id_there);
        if (it != right_feature_of_id.end() && right_taken[it->second]) {
          left_guided[k].status = MatchStatus::kUnmatched;
          left_guided[k].reason = "it lands on right flower #" + std::to_string(id_there) + ", matched to another flower";
          continue;
        }
        if (it != right_feature_of_id.end()) landed_feature[k] = it->second;
        left_guided_right_id[k] = id_there;
      }
      left_guided_ok[k] = true;
    }
    // The right-only stamens' dense disparity: the matcher on the mirrored, swapped pair
    // (x_left = x_right + d there becomes x_right' = x_left' - d).
    std::vector<int> right_open;
    for (size_t j = 0; j < rf.size(); ++j) {
      if (!right_taken[j] && std::find(landed_feature.begin(), landed_feature.end(), static_cast<int>(j)) == landed_feature.end()) {
        right_open.push_back(static_cast<int>(j));
      }
    }
    std::vector<std::optional<DenseGuess>> right_dense(rf.size());
    if (options_.refine_with_disparity && !right_open.empty()) {
      cv::Mat mirrored_left;
      cv::Mat mirrored_right;
      cv::Mat mirrored_labels;
      cv::flip(right_rect, mirrored_left, 1);
      cv::flip(left_rect, mirrored_right, 1);
      cv::flip(right_stamens, mirrored_labels, 1);
      const int w = right_rect.cols;
      const cv::Rect frame(0, 0, w, right_rect.rows);
      std::vector<DisparityRoi> rois;
      std::vector<int> ids;
      std::vector<int> roi_feature;
      for (int j : right_open) {
        const int id = right_detections.flowers[rf_of[j]].id;
        const Eigen::Vector2d c(w - 1 - rf[j].centroid_px.x(), rf[j].centroid_px.y());
        const cv::Point p(static_cast<int>(std::lround(c.x())), static_cast<int>(std::lround(c.y())));
        const cv::Rect search = cv::Rect(p.x - 60, p.y - 60, 121, 121) & frame;
        if (search.empty()) continue;
        const cv::Mat own = mirrored_labels(search) == id;
        if (cv::countNonZero(own) < 3) continue;
        rois.push_back({cv::boundingRect(own) + search.tl(), -1, -1});
        ids.push_back(id);
        roi_feature.push_back(j);
      }
      if (!rois.empty()) {
        auto d = RoiDisparity(mirrored_left, mirrored_right, mirrored_labels, rois, ids);
        if (!d.ok()) return d.error();
        for (size_t r = 0; r < rois.size(); ++r) {
          const cv::Rect& box = rois[r].rect;
          auto region = RobustRegionDisparity((*d)(box), mirrored_labels(box) == ids[r], options_.region_depth);
          if (!region.ok() || region->disparity_px < options_.disparity.min_disparity + 1.0 ||
              region->disparity_px > options_.disparity.max_disparity - 1.0) {
            continue;
          }
          right_dense[roi_feature[r]] = DenseGuess{region->disparity_px, region->sigma_px};
        }
      }
    }
    for (int j : right_open) {
      if (rf[j].area_px > 0.0 && rf[j].area_px < kMinGuidedStamenPx) continue;
      const FlowerDetection& f = right_detections.flowers[rf_of[j]];
      auto g = GuidedEpipolarMatch(right_rect, left_rect, rf[j].centroid_px, radius_of(f, rf[j].area_px), lo, hi,
                                   EpipolarDirection::kRightToLeft, options_.guided);
      if (!g.ok()) return g.error();
      const GuidedMatch m = decide(*g, right_dense[j], right_rect, left_rect, right_stamens, f.id, rf[j].centroid_px, 1.0);
      // Where a left stamen lies, that flower had its own chance: no second guess.
      if (m.status == MatchStatus::kMatched && OwnStamenAt(left_stamens, m.other_px, lf, lf_of, left_detections) == 0) {
        right_guided.push_back({j, m});
      }
    }
    // Uniqueness among the guided matches: two that land on one place (or one right flower)
    // are both left out.
    constexpr double kSamePlacePx = 6.0;
    std::vector<Eigen::Vector2d> guided_left;
    std::vector<Eigen::Vector2d> guided_right;
    std::vector<int> guided_landed;
    std::vector<std::pair<int, int>> guided_of;  // (0 = left-only k / 1 = right-only index)
    for (size_t k = 0; k < lf.size(); ++k) {
      if (!left_guided_ok[k]) continue;
      guided_left.push_back(lf[k].centroid_px);
      guided_right.push_back(left_guided[k].other_px);
      guided_landed.push_back(landed_feature[k]);
      guided_of.emplace_back(0, static_cast<int>(k));
    }
    for (size_t r = 0; r < right_guided.size(); ++r) {
      guided_left.push_back(right_guided[r].match.other_px);
      guided_right.push_back(rf[right_guided[r].feature].centroid_px);
      guided_landed.push_back(right_guided[r].feature);
      guided_of.emplace_back(1, static_cast<int>(r));
    }
    std::vector<std::string> rejected(guided_of.size());
    std::vector<MatchStatus> rejected_as(guided_of.size(), MatchStatus::kUnmatched);
    for (size_t a = 0; a < guided_of.size(); ++a) {
      for (size_t b = a + 1; b < guided_of.size(); ++b) {
        const bool same_right = (guided_right[a] - guided_right[b]).norm() < kSamePlacePx ||
                                (guided_landed[a] >= 0 && guided_landed[a] == guided_landed[b]);
        const bool same_left = (guided_left[a] - guided_left[b]).norm() < kSamePlacePx;
        if (!same_right && !same_left) continue;
        for (size_t c : {a, b}) {
          rejected[c] = "another flower's guided match lands on the same place";
          rejected_as[c] = MatchStatus::kAmbiguous;
        }
      }
    }
    // The disparity-gradient limit against every centroid or dense match.
    for (size_t a = 0; a < guided_of.size(); ++a) {
      if (!rejected[a].empty()) continue;
      for (size_t k = 0; k < lf.size(); ++k) {
        if (final_right[k] < 0) continue;
        const Eigen::Vector2d matched_right = lf[k].centroid_px - Eigen::Vector2d(final_disparity[k], 0.0);
        const double tau = DisparityGradient(guided_left[a], guided_right[a], lf[k].centroid_px, matched_right);
        if (tau > options_.matching.max_disparity_gradient) {
          rejected[a] = "its guided match breaks the disparity-gradient limit with flower #" +
                        std::to_string(left_detections.flowers[lf_of[k]].id);
          break;
        }
      }
    }
    for (size_t a = 0; a < guided_of.size(); ++a) {
      const auto [side, index] = guided_of[a];
      if (side == 0) {
        if (!rejected[a].empty()) {
          left_guided_ok[index] = false;
          left_guided[index].status = rejected_as[a];
          left_guided[index].reason = rejected[a];
        } else if (landed_feature[index] >= 0) {
          final_right[index] = landed_feature[index];
          final_disparity[index] = left_guided[index].disparity_px;
        }
      } else if (!rejected[a].empty()) {
        right_guided[index].match.status = rejected_as[a];
      }
    }
    for (const RightGuided& r : right_guided) {
      if (r.match.status != MatchStatus::kMatched) ++result.right_only_unlocated;
    }
    for (size_t j = 0; j < rf.size(); ++j) {
      const bool partnered = std::find(final_right.begin(), final_right.end(), static_cast<int>(j)) != final_right.end();
      const bool located_alone = std::any_of(right_guided.begin(), right_guided.end(), [&](const RightGuided& r) {
        return r.feature == static_cast<int>(j);
      });
      if (!partnered && !located_alone) ++result.right_only_unlocated;
    }
    for (size_t k = 0; k < lf.size(); ++k) {
      if (left_guided_ok[k]) method[k] = MatchMethod::kGuided;
    }
  }
  result.timings.disparity_ms = stage.ElapsedMs();

  stage.Restart();
  // Triangulates a matched flower into `out`: the pistil, its covariance and the growth axis
  // (the detector's monocular axis, turned into the left camera frame by axis_to_left, else
  // the ellipse). False (with the reason) when the disparity gives no point.
  auto locate_matched = [&](LocatedFlower& out, const Eigen::Vector2d& left_rectified,
                            const Eigen::Vector2d& right_rectified, double disparity, double sigma,
                            const FlowerDetection& f, const Eigen::Matrix3d& axis_to_left) {
    auto point = stereo_.RectifiedToLeft(left_rectified, disparity);
    if (!point.ok()) {
      out.reason = point.error().message;
      return false;
    }
    out.status = LocateStatus::kLocated;
    out.pistil_mm = *point;
    out.disparity_px = disparity;
    out.epipolar_error_px = left_rectified.y() - right_rectified.y();
    out.disparity_sigma_px = sigma;
    out.pistil_covariance_mm2 = CovarianceInLeft(stereo_, left_rectified, disparity, options_.pixel_sigma_px,
                                                 out.disparity_sigma_px, options_.baseline_sigma_mm);
    out.depth_sigma_mm = std::sqrt(out.pistil_covariance_mm2(2, 2));
    // No petal plane from two centroids: the detector's monocular axis, else the ellipse.
    const MonocularAxis mono = MonocularAxisOf(f, options_.detector.growth);
    const bool use_mono = options_.axis_mode != AxisMode::kStereo && mono.axis.allFinite();
    const Eigen::Vector3d axis = use_mono ? Eigen::Vector3d((axis_to_left * mono.axis).normalized())
                                          : EllipseGrowthAxis(stereo_, out.pistil_px, out.centre_px, f.tilt_deg);
    if (axis.allFinite()) {
      out.growth_axis = axis;
      out.axis_source = use_mono ? AxisSource::kMonocular : AxisSource::kEllipse;
      if (use_mono) out.axis_sigma_deg = mono.sigma_rad * 180.0 / kPi;
      out.tilt_deg = TiltDeg(out.pistil_mm, axis);
      const Eigen::Vector3d ray_b = stereo_.rect_from_left().transpose() *
                                    RectifiedRay(stereo_, stereo_.LeftToRectified(out.centre_px));
      out.centre_mm = NearestOnAxis(out.pistil_mm, axis, ray_b);
    }
    return true;
  };
  std::vector<int> feature_of(left_detections.flowers.size(), -1);
  for (size_t k = 0; k < lf_of.size(); ++k) feature_of[lf_of[k]] = static_cast<int>(k);
  for (size_t i = 0; i < left_detections.flowers.size(); ++i) {
    const FlowerDetection& f = left_detections.flowers[i];
    LocatedFlower out = FromDetection(f);
    out.status = LocateStatus::kUnmatched;
    const int k = feature_of[i];
    if (k < 0) {
      out.reason = "no stamen or pistil found to match";
      result.flowers.push_back(out);
      continue;
    }
    out.pistil_px = left_feature_px[i];
    const FeatureMatch& m = matches->left[k];
    const bool guided = left_guided_ok[k];
    if (final_right[k] < 0 && !guided) {
      out.status = m.status == MatchStatus::kAmbiguous || left_guided[k].status == MatchStatus::kAmbiguous
                       ? LocateStatus::kAmbiguous
                       : LocateStatus::kUnmatched;
      out.reason = m.reason;
      if (!left_guided[k].reason.empty()) out.reason += "; guided search: " + left_guided[k].reason;
      result.flowers.push_back(out);
      continue;
    }
    const int j = final_right[k];
    const double disparity = guided ? left_guided[k].disparity_px : final_disparity[k];
    const Eigen::Vector2d right_rectified =
        guided ? left_guided[k].other_px : Eigen::Vector2d(rf[j].centroid_px);
    // Centroid and guided disparities carry both points' 2D error (sqrt(2) times one
    // point's); dense ones their region's.
    const double sigma = dense[k] ? dense_sigma[k] : std::sqrt(2.0) * options_.pixel_sigma_px;
    if (!locate_matched(out, lf[k].centroid_px, right_rectified, disparity, sigma, f, Eigen::Matrix3d::Identity())) {
      result.flowers.push_back(out);
      continue;
    }
    out.right_id = j >= 0 ? right_detections.flowers[rf_of[j]].id : left_guided_right_id[k];
    out.right_px = j >= 0 && !guided ? right_feature_px[rf_of[j]] : stereo_.RectifiedToRightPixel(right_rectified);
    out.dense_match = dense[k];
    out.match_method = method[k];
    out.detected_in = out.right_id >= 0 ? DetectedIn::kBoth : DetectedIn::kLeft;
    if (guided) out.match_score = left_guided[k].score;
    result.flowers.push_back(out);
    ++result.matched;
  }
  // The flowers only the right view's detector found, located by guided matching.
  int next_id = 0;
  for (const FlowerDetection& f : left_detections.flowers) next_id = std::max(next_id, f.id);
  for (const RightGuided& r : right_guided) {
    if (r.match.status != MatchStatus::kMatched) continue;
    const FlowerDetection& f = right_detections.flowers[rf_of[r.feature]];
    LocatedFlower out = FromDetection(f);
    out.id = ++next_id;
    const Eigen::Vector2d right_px = right_feature_px[rf_of[r.feature]];
    const Eigen::Matrix3d left_from_right = stereo_.rect_from_left().transpose() * stereo_.rect_from_right();
    const Eigen::Vector2d left_px = stereo_.RectifiedToLeftPixel(r.match.other_px);
    if (!left_px.allFinite()) continue;
    // The right view's outline and ellipse, carried over by the feature's shift.
    const Eigen::Vector2d shift = left_px - right_px;
    out.bbox += cv::Point(static_cast<int>(std::lround(shift.x())), static_cast<int>(std::lround(shift.y())));
    out.centre_px += shift;
    out.pistil_px = left_px;
    if (!locate_matched(out, r.match.other_px, rf[r.feature].centroid_px, r.match.disparity_px,
                       std::sqrt(2.0) * options_.pixel_sigma_px, f, left_from_right)) {
      continue;
    }
    out.right_id = f.id;
    out.right_px = right_px;
    out.match_method = MatchMethod::kGuided;
    out.detected_in = DetectedIn::kRight;
    out.match_score = r.match.score;
    result.flowers.push_back(out);
    ++result.matched;
  }
  result.timings.locate_ms = stage.ElapsedMs();
  result.timings.total_ms = total.ElapsedMs();
  (void)size;
  return result;
}

}  // namespace anthesis::vision
