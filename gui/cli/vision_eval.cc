#include "gui/cli/vision_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/detection_matching.h"
#include "vision/keypoints.h"
#include "vision/overlay.h"

namespace anthesis::cli {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

cv::Point2d ToCv(const Eigen::Vector2d& p) { return {p.x(), p.y()}; }

bool IsTarget(const robot::sim::FlowerViewTruth& t, const VisionEvalOptions& o) {
  return t.visible_fraction >= o.min_visible_fraction && t.visible_pixels >= o.min_visible_px && t.pistil_visible;
}

}  // namespace

Status ValidateEvalOptions(const VisionEvalOptions& options) {
  if (!(options.min_visible_fraction >= 0.0 && options.min_visible_fraction <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "min_visible_fraction must be in [0, 1]");
  }
  if (options.min_visible_px < 0) return MakeError(ErrorCode::kInvalidArgument, "min_visible_px must be >= 0");
  if (!(options.match_iou > 0.0 && options.match_iou <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "match_iou must be in (0, 1]");
  }
  return options.detector.Validate();
}

// Fills eval->missed: for every unmatched target, how much of it the mask and each detection
// region hold.
static void DescribeMissed(const robot::sim::RenderedView& view, const VisionEvalOptions& options,
                    const vision::MatchResult& matches, SceneEval* eval) {
  std::map<int, int> matched_label_of;  // detection index -> truth label
  for (const auto& m : matches.matches) matched_label_of[m.detection_index] = m.truth_label;
  cv::Mat labels;
  view.instance_mask.convertTo(labels, CV_32S);
  for (const auto& t : view.truth.flowers) {
    if (!IsTarget(t, options)) continue;
    bool matched = false;
    for (const auto& m : matches.matches) matched = matched || m.truth_label == t.id;
    if (matched) continue;
    MissedTarget miss;
    miss.truth_id = t.id;
    miss.visible_fraction = t.visible_fraction;
    const cv::Mat target = labels == t.id;
    const double visible = cv::countNonZero(target);
    miss.visible_px = static_cast<int>(visible);
    if (visible > 0 && !eval->detection.mask.empty()) {
      miss.segmented_fraction = cv::countNonZero(target & eval->detection.mask) / visible;
      for (size_t d = 0; d < eval->detection.flowers.size(); ++d) {
        const auto& f = eval->detection.flowers[d];
        if (f.contour.empty()) continue;
        cv::Mat region = cv::Mat::zeros(target.size(), CV_8UC1);
        cv::drawContours(region, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(255), cv::FILLED);
        region &= eval->detection.mask;
        const double inter = cv::countNonZero(region & target);
        if (inter < 0.1 * visible) continue;
        ++miss.detections_touching;
        if (inter / visible > miss.cover_fraction) {
          miss.cover_detection = static_cast<int>(d);
          miss.cover_fraction = inter / visible;
          miss.cover_iou = inter / (cv::countNonZero(region) + visible - inter);
          const auto it = matched_label_of.find(static_cast<int>(d));
          miss.cover_matched_other = it != matched_label_of.end() && it->second != t.id;
        }
      }
    }
    eval->missed.push_back(miss);
  }
}

Expected<SceneEval> EvaluateView(const robot::sim::RenderedView& view, const VisionEvalOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(ValidateEvalOptions(options));
  SceneEval eval;
  const cv::Mat truth_mask = view.instance_mask > 0;
  for (const auto method : options.methods) {
    vision::SegmentationOptions seg_options = options.detector.segmentation;
    seg_options.method = method;
    Stopwatch watch;
    auto seg = vision::SegmentFlowers(view.image, options.species, seg_options);
    const double ms = watch.ElapsedMs();
    if (!seg.ok()) return seg.error();
    auto score = vision::ScoreMask(seg->mask, truth_mask);
    if (!score.ok()) return score.error();
    eval.segmentation[vision::SegmentationMethodName(method)] = *score;
    eval.segmentation_ms[vision::SegmentationMethodName(method)] = ms;
  }

  vision::DetectorOptions detector = options.detector;
  detector.species = options.species;
  if (options.use_camera && !detector.camera) detector.camera = view.truth.camera;
  auto detection = vision::DetectFlowers(view.image, detector);
  if (!detection.ok()) return detection.error();
  eval.detection = std::move(*detection);
  eval.detect_timings = eval.detection.timings;
  eval.detect_ms = eval.detection.total_ms;
  eval.detections = static_cast<int>(eval.detection.flowers.size());
  auto matches = vision::MatchDetections(eval.detection, view.instance_mask, options.match_iou);
  if (!matches.ok()) return matches.error();
  eval.matched_detections = static_cast<int>(matches->matches.size());

  std::map<int, const robot::sim::FlowerViewTruth*> by_id;
  for (const auto& t : view.truth.flowers) {
    by_id[t.id] = &t;
    if (IsTarget(t, options)) ++eval.targets;
  }
  for (const auto& m : matches->matches) {
    const auto it = by_id.find(m.truth_label);
    if (it == by_id.end() || !IsTarget(*it->second, options)) continue;
    const auto& t = *it->second;
    const auto& f = eval.detection.flowers[m.detection_index];
    ++eval.matched_targets;
    FlowerEval fe;
    fe.truth_id = t.id;
    fe.iou = m.iou;
    fe.pistil_found = f.pistil_found;
    fe.orientation_true_deg = t.orientation_deg;
    fe.orientation_est_deg = f.orientation_deg;
    fe.orientation_error_deg = f.pistil_found && std::isfinite(f.orientation_deg)
                                   ? vision::AngleDifferenceDeg(f.orientation_deg, t.orientation_deg)
                                   : kNaN;
    fe.arrow_length_px = t.arrow_length_px;
    fe.tilt_true_deg = t.tilt_deg;
    fe.tilt_est_deg = f.tilt_deg;
    fe.pistil_error_px = f.pistil_found ? cv::norm(f.pistil - ToCv(t.pistil_px)) : kNaN;
    fe.centre_error_px = cv::norm(f.centre - ToCv(t.centre_px));
    fe.stamen_error_px = f.stamen_centroid && t.stamen_visible_pixels > 0
                             ? cv::norm(*f.stamen_centroid - ToCv(t.stamen_centroid_px))
                             : kNaN;
    fe.paper_orientation_error_deg = f.pistil_found && std::isfinite(f.paper_orientation_deg)
                                         ? vision::AngleDifferenceDeg(f.paper_orientation_deg, t.orientation_deg)
                                         : kNaN;
    const double arrow_deg = vision::OrientationDeg(f.pistil, f.centre);
    fe.arrow_error_deg = f.pistil_found && std::isfinite(arrow_deg)
                             ? vision::AngleDifferenceDeg(arrow_deg, t.orientation_deg)
                             : kNaN;
    fe.visible_fraction = t.visible_fraction;
    fe.pistil_est_px = f.pistil;
    fe.pistil_true_px = ToCv(t.pistil_px);
    fe.centre_est_px = f.centre;
    fe.centre_true_px = ToCv(t.centre_px);
    fe.ellipse_centre_px = f.ellipse.centre;
    fe.semi_major_px = f.ellipse.semi_major_px;
    fe.growth_axis_deg = f.growth.valid ? f.growth.axis_deg : kNaN;
    fe.axis_error_deg = kNaN;
    fe.axis_side_error_deg = kNaN;
    fe.growth_tilt_est_deg = kNaN;
    fe.axis_in_camera_error_deg = kNaN;
    if (f.growth.valid) {
      const double d = vision::AngleDifferenceDeg(f.growth.axis_deg, t.orientation_deg);
      fe.axis_error_deg = std::min(d, 180.0 - d);
      fe.axis_side_error_deg = vision::AngleDifferenceDeg(f.growth.axis_side_deg, t.orientation_deg);
      fe.growth_tilt_est_deg = f.growth.tilt_deg;
      fe.axis_ratio = f.growth.axis_ratio;
      fe.asymmetry = f.growth.asymmetry;
      fe.sign_confidence = f.growth.sign_confidence;
      fe.growth_source = f.growth.source;
      if (f.growth.axis_in_camera) {
        const cv::Vec3d& a = *f.growth.axis_in_camera;
        const double dot = a[0] * t.axis_in_camera.x() + a[1] * t.axis_in_camera.y() + a[2] * t.axis_in_camera.z();
        fe.axis_in_camera_error_deg = std::acos(std::clamp(dot, -1.0, 1.0)) * 180.0 / M_PI;
      }
    }
    eval.flowers.push_back(fe);
  }
  DescribeMissed(view, options, *matches, &eval);
  return eval;
}

Expected<cv::Mat> TruthOverlay(const robot::sim::RenderedView& view, const vision::DetectionResult& detection) {
  auto overlay = vision::RenderOverlay(view.image, detection);
  if (!overlay.ok()) return overlay.error();
  cv::Mat canvas = *overlay;
  for (const auto& t : view.truth.flowers) {
    if (t.visible_pixels <= 0) continue;
    const cv::Point2d a = ToCv(t.pistil_px);
    const cv::Point2d b = ToCv(t.centre_px);
    const double length = std::max(25.0, 3.0 * cv::norm(b - a));
    const double th = t.orientation_deg * M_PI / 180.0;
    const cv::Point2d tip = a + cv::Point2d(std::cos(th), std::sin(th)) * length;
    cv::arrowedLine(canvas, a, tip, cv::Scalar(0, 0, 0), 1, cv::LINE_AA, 0, 0.2);
    cv::circle(canvas, a, 2, cv::Scalar(0, 255, 0), cv::FILLED, cv::LINE_AA);
  }
  return canvas;
}

}  // namespace anthesis::cli
