// Scoring the 2D vision on rendered scenes with ground truth (robot/sim): segmentation pixel
// scores per method, detection recall/precision per flower, orientation, tilt, pistil, centre
// and stamen errors, timings. Shared by `anthesis bench vision`, `anthesis demo` and the
// accuracy-floor tests.
//
// Matching: a detection and a true flower match when the detection's region and the flower's
// visible pixels have IoU >= match_iou (one-to-one, by decreasing IoU). "Target" flowers are
// the ones a detector should find: visible_fraction >= min_visible_fraction, at least
// min_visible_px visible pixels and the pistil (stamen disc) visible. Recall = matched targets /
// targets; precision = detections matched to any true flower (target or not) / detections.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "robot/sim/renderer.h"
#include "vision/detector.h"
#include "vision/segmentation.h"
#include "vision/segmentation_metrics.h"

namespace anthesis::cli {

struct VisionEvalOptions {
  vision::Species species = vision::Species::kCantaloupe;
  // Segmentation methods to score (pixel P/R/F1 against the instance mask > 0).
  std::vector<vision::SegmentationMethod> methods = {vision::SegmentationMethod::kBest,
                                                     vision::SegmentationMethod::kTwoLevel,
                                                     vision::SegmentationMethod::kOtsu};
  vision::DetectorOptions detector;   // species is set from `species`
  double min_visible_fraction = 0.6;  // target flowers: at least this share visible
  int min_visible_px = 300;           // ... and this many visible pixels
  double match_iou = 0.3;             // detection <-> flower IoU needed for a match
  // Give the detector the view's camera model (lens distortion, perspective) unless
  // detector.camera is already set; false = the detector works without one.
  bool use_camera = true;
};

// One matched target flower.
struct FlowerEval {
  uint64_t seed = 0;  // scene seed (set by the caller that knows it)
  int truth_id = 0;
  double iou = 0.0;
  bool pistil_found = false;
  double orientation_true_deg = 0.0;  // truth, (-180, 180]
  double orientation_est_deg = 0.0;   // detector, [0, 360) or NaN
  double orientation_error_deg = 0.0; // smallest angle between them; NaN without a pistil
  double arrow_length_px = 0.0;       // true |B - A|
  double tilt_true_deg = 0.0;
  double tilt_est_deg = 0.0;
  double pistil_error_px = 0.0;       // |A_est - A_true|; NaN without a pistil
  double centre_error_px = 0.0;       // |B_est - B_true|
  double stamen_error_px = 0.0;       // chrysanthemum: |stamen centroid est - true|; else NaN
  // Paper C's arrow A -> ellipse centre, and the parts of the silhouette-moment estimate.
  double paper_orientation_error_deg = 0.0;  // NaN without a pistil
  double arrow_error_deg = 0.0;      // A -> centre (petal tips or ellipse) alone; NaN without a pistil
  double axis_error_deg = 0.0;       // minor axis vs truth, side ignored, [0, 90]; NaN if none
  double axis_side_error_deg = 0.0;  // minor axis on the centroid's side vs truth
  double growth_tilt_est_deg = 0.0;  // acos(b/a) in the pistil-facing view; NaN if none
  double axis_ratio = 0.0;
  double asymmetry = 0.0;
  double sign_confidence = 0.0;
  std::string growth_source;         // "axis", "fused", "arrow" or "" (not run)
  double visible_fraction = 0.0;     // truth
  double axis_in_camera_error_deg = 0.0;  // angle between the 3D axis estimate and the truth; NaN if none
  // The key points themselves (px), for finding which one carries an orientation error.
  cv::Point2d pistil_est_px, pistil_true_px;  // A (estimate = B when no pistil was found)
  cv::Point2d centre_est_px, centre_true_px;  // B used for the arrow; true = ring centre's projection
  cv::Point2d ellipse_centre_px;              // the fitted ellipse's centre
  double semi_major_px = 0.0;                 // the fitted ellipse's semi-major axis
  double growth_axis_deg = 0.0;               // the minor axis' image angle [0, 180); NaN if none
};

// One target flower no detection matched, and what became of it (for finding where flowers
// are lost: not segmented, fused into a neighbour's detection, or cut into pieces).
struct MissedTarget {
  uint64_t seed = 0;  // scene seed (set by the caller that knows it)
  int truth_id = 0;
  double visible_fraction = 0.0;  // truth
  int visible_px = 0;             // truth
  double segmented_fraction = 0.0;  // share of its visible pixels in the detector's flower mask
  // The detection that covers most of its visible pixels: that share, their IoU, and whether
  // that detection was matched to another true flower (the two are fused); -1 / 0 when none.
  int cover_detection = -1;         // index into SceneEval::detection.flowers
  double cover_fraction = 0.0;
  double cover_iou = 0.0;
  bool cover_matched_other = false;
  int detections_touching = 0;      // detections holding >= 10 % of its visible pixels
};

struct SceneEval {
  std::map<std::string, vision::PixelScores> segmentation;  // by method name
  std::map<std::string, double> segmentation_ms;            // wall-clock per method
  int targets = 0;              // target flowers in the view
  int matched_targets = 0;
  int detections = 0;
  int matched_detections = 0;   // detections matched to any true flower
  std::vector<FlowerEval> flowers;  // matched targets
  std::vector<MissedTarget> missed;  // unmatched targets
  vision::StageTimings detect_timings;
  double detect_ms = 0.0;
  vision::DetectionResult detection;  // what the detector returned (for overlays)
};

Status ValidateEvalOptions(const VisionEvalOptions& options);

// Scores one rendered view.
Expected<SceneEval> EvaluateView(const robot::sim::RenderedView& view, const VisionEvalOptions& options);

// The detection overlay plus the truth: true pistils (green dots) and true arrows A -> B
// (black), as in paper C's Figure 11.
Expected<cv::Mat> TruthOverlay(const robot::sim::RenderedView& view, const vision::DetectionResult& detection);

}  // namespace anthesis::cli
