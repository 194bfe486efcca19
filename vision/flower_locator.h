// Flowers in 3D from two views (ALGORITHMS.md C3, C4, H2, H3), by both papers' methods:
//   - two views of one camera moved by the gantry (paper C): flowers detected in the first
//     view, dense census/SGM disparity in their ROIs of the rectified pair, a robust depth
//     over the pistil region, back-projection of the pistil A; the 3D growth axis from a plane
//     through the outer petal band (or, failing that, from the petal ellipse's tilt and the
//     arrow A -> B);
//   - a binocular head (paper H): flowers detected in both views, stamen centroids matched
//     under the epipolar, uniqueness and disparity-gradient constraints, and triangulated.
// Everything comes out in the reference (first / left) camera's frame: x right, y down,
// z forward, mm. Flowers that cannot be located are reported with a reason, never guessed.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/detector.h"
#include "vision/disparity.h"
#include "vision/guided_matching.h"
#include "vision/region_depth.h"
#include "vision/stereo_matching.h"
#include "vision/stereo_rectification.h"

namespace anthesis::vision {

enum class LocateStatus {
  kLocated,    // 3D position known
  kUnmatched,  // binocular: no partner in the other view (or no feature point)
  kAmbiguous,  // binocular: several equally consistent partners
  kNoDepth,    // two-view: too few valid disparities at the pistil
};
const char* LocateStatusName(LocateStatus status);  // "located", "unmatched", "ambiguous", "no_depth"

enum class AxisSource {
  kNone,        // no growth axis
  kPetalPlane,  // normal of a robust plane through the outer petal band (3D from disparity)
  kEllipse,     // petal ellipse: tilt acos(b/a) towards the image arrow A -> B
  kMonocular,   // the detector's monocular axis (silhouette moments in the pistil-facing view)
  kFused,       // petal plane and monocular axis averaged by their expected errors
};
// "none", "petal_plane", "ellipse", "monocular", "fused"
const char* AxisSourceName(AxisSource source);

// Binocular: how a flower's partner in the other view was found.
enum class MatchMethod {
  kNone,      // not matched (or two-view)
  kCentroid,  // stamen centroids under the epipolar, uniqueness and disparity-gradient rules
  kDense,     // dense disparity of the stamen region landed on a right-view stamen
  kGuided,    // one view's detector missed it: its patch found along the epipolar line
  kPatchTie,  // centroid candidates tied: its patch along the epipolar line chose one
              // (LocatorOptions::patch_tie_break)
};
// "none", "centroid", "dense", "guided", "patch-tie"
const char* MatchMethodName(MatchMethod method);

// Binocular: which views' detectors found the flower.
enum class DetectedIn {
  kLeft,   // the reference view only (two-view: always)
  kRight,  // the right view only (located by guided matching into the left view)
  kBoth,
};
const char* DetectedInName(DetectedIn views);  // "left", "right", "both"

// Which growth axes the locator combines.
enum class AxisMode {
  kStereo,     // the petal plane, the ellipse when there is no plane (stereo-v2)
  kFused,      // the petal plane and the detector's monocular axis weighted by their expected
               // errors; either alone when the other is missing; the ellipse last
  kMonocular,  // the detector's monocular axis; the petal plane, then the ellipse, without it
};

struct LocatorOptions {
  DetectorOptions detector;    // the 2D detector (its species decides what is looked for)
  DisparityOptions disparity;  // two-view: the matcher run in the flower ROIs
  double min_depth_mm = 120.0;  // working range: it sets the disparity search range
  double max_depth_mm = 700.0;
  // Two-view, coarse to fine: census WTA on the half-size pair over the whole working range
  // gives each flower its disparity d, then the full-size matcher searches only d - window + 1
  // .. d + window around it (2 x window disparities, a multiple of the cost vectors' width; a
  // flower spans a few mm of depth, the working range a hundred px of disparity); a flower
  // whose disparity lands on the window's edge is searched again over the whole range.
  // 0: one full-range pass.
  int coarse_window_px = 16;
  // Two-view: the full-size SGM passes' run-in around each flower ROI (DisparityOptions::
  // sgm_run_in_px; the binocular matcher keeps disparity.sgm_run_in_px). 8 px cut a cantaloupe
  // call's instructions by a further ~8 % (session 11): dev seeds 2001/3001 x60 success equal,
  // axis 4.129 -> 4.122 / 4.160 -> 4.107 deg, but |dz| 1.8268 -> 1.8312 mm on 2001: not the
  // default while it is not shown to be no worse.
  int two_view_run_in_px = 16;
  RegionDepthOptions region_depth;   // the robust pistil depth
  double pistil_radius_fraction = 0.25;  // pistil region: a disc of this share of the ellipse's
                                         // semi-minor axis (kept within 3..15 px)
  double petal_band_fraction = 0.35;  // outer band of the flower (share of its radius) for the
                                      // petal plane
  // Two-view: the pistil region must look alike in both views where its disparity points:
  // mean grey level within second_view_tolerance + second_view_gain times the brighter mean
  // (shading and exposure may change a little), and mean chromaticities (channel / sum, L1)
  // within second_view_max_chromaticity_diff (the same surface keeps its hue). Census matching
  // ignores colour, and SGM fills a pistil hidden in the second view (a leaf in front) with
  // its surroundings' disparity: without the check it would get the occluder's depth.
  bool second_view_check = true;
  double second_view_tolerance = 20.0;
  double second_view_gain = 0.25;
  double second_view_max_chromaticity_diff = 0.1;
  int boundary_px = 2;                // pixels along the outline left out (mixed disparities)
  AxisMode axis_mode = AxisMode::kFused;
  int min_plane_points = 40;          // fewer valid band pixels: fall back to the ellipse
  double max_plane_rms_mm = 3.0;      // a rougher band is no plane: fall back to the ellipse
  FeatureMatchOptions matching;       // binocular (its disparity range comes from the depths)
  // Binocular, beyond paper H: dense disparity over each stamen region refines the depth of a
  // centroid match (a stamen half hidden in one view moves its centroid) and, where the
  // centroids found no partner, a stamen region whose disparity lands on a right-view stamen
  // is matched to it.
  bool refine_with_disparity = true;
  double refine_window_px = 8.0;      // search 2 x this disparities (d - window + 1 .. d + window)
                                      // around a centroid match's disparity d
  // Binocular, beyond paper H: a flower that only one view's detector found (the other missed
  // it) is searched for along its epipolar line in the other view (vision/guided_matching.h),
  // within the disparity range; the match must not land on another matched flower, must be
  // unique among the guided matches and keep the disparity-gradient limit with every match.
  bool guided_matching = true;
  GuidedMatchOptions guided;
  // Binocular chrysanthemum, beyond paper H (session 8): a detection with no stamen region of
  // its own (often a lit fragment of a shaded flower whose disc lies just outside its outline)
  // takes the nearest yellow disc around it that no other detection's stamen holds (yellowness
  // above detector.stamen.min_yellowness, compact, within a few disc radii of its outline) as
  // its feature point, instead of the dark-blob pistil or nothing. Measured in
  // docs/vision-2d.md (session 8, binocular matching).
  bool stamen_near_stamenless = true;
  // Binocular, beyond paper H (session 8): a stamen left ambiguous by the centroid matcher
  // (two equally consistent assignments) is searched for by its patch along its epipolar line
  // (vision/guided_matching.h); when the patch match is unique, its stamen looks alike there and
  // it lands on one of its candidates, that candidate is its partner (at the patch's disparity).
  bool patch_tie_break = true;
  double pixel_sigma_px = 0.7;        // 2D error of A / the stamen centroids, per axis
  double baseline_sigma_mm = 0.05;    // error of the baseline (gantry repeatability, calibration)

  Status Validate() const;
};

struct LocatedFlower {
  int id = 0;                    // the detection's id in the reference view
  LocateStatus status = LocateStatus::kNoDepth;
  std::string reason;            // why not located
  cv::Rect bbox;                 // reference view, px
  Eigen::Vector2d pistil_px = Eigen::Vector2d::Zero();  // A (stamen centroid for binocular), px
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // B, ellipse centre, px
  double score = 0.0;            // the detector's confidence
  Eigen::Vector3d pistil_mm = Eigen::Vector3d::Constant(std::nan(""));  // A in the camera frame
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Constant(std::nan(""));  // B: on the axis, nearest to B's ray
  Eigen::Vector3d growth_axis = Eigen::Vector3d::Constant(std::nan(""));  // unit, A -> B
  AxisSource axis_source = AxisSource::kNone;
  double axis_sigma_deg = std::nan("");  // expected error of growth_axis (plane, monocular or fused)
  double tilt_deg = std::nan("");  // angle between the axis and the direction to the camera
  Eigen::Matrix3d pistil_covariance_mm2 = Eigen::Matrix3d::Zero();
  double depth_sigma_mm = std::nan("");     // 1-sigma of the pistil depth
  double disparity_px = std::nan("");       // rectified disparity used
  double disparity_sigma_px = std::nan("");
  int disparity_pixels = 0;                 // two-view: valid disparities in the pistil region
  int right_id = -1;                        // binocular: matched detection in the right view (-1: none,
                                            // e.g. a guided match where the right detector saw nothing)
  bool dense_match = false;                 // binocular: the match or its depth came from dense disparity
  MatchMethod match_method = MatchMethod::kNone;  // binocular: how the partner was found
  DetectedIn detected_in = DetectedIn::kLeft;     // binocular: which views' detectors found it
  Eigen::Vector2d right_px = Eigen::Vector2d::Constant(std::nan(""));  // binocular: the partner's feature, right image px
  double match_score = std::nan("");        // binocular, guided: NCC of the match along the line
  double epipolar_error_px = std::nan("");  // binocular: y_l - y_r of the match
};

struct LocateTimings {
  double detect_ms = 0.0;     // 2D detection (both views for binocular)
  double rectify_ms = 0.0;    // rectification of the pair (two-view with detection in the same
                              // call: of the second view on the other core during detection,
                              // so total_ms is less than the stages' sum, and of the first
                              // view's flower surroundings after it)
  double disparity_ms = 0.0;  // two-view: ROI disparity; binocular: matching
  double locate_ms = 0.0;     // depths, planes, triangulation, axes
  double total_ms = 0.0;
  double StereoMs() const { return rectify_ms + disparity_ms + locate_ms; }  // all but detection
};

struct LocateResult {
  // One per reference-view detection, by its id; binocular: then the flowers only the right
  // view's detector found and guided matching located (ids after the reference view's).
  std::vector<LocatedFlower> flowers;
  int right_detections = 0;            // binocular: detections in the right view
  int right_only_unlocated = 0;        // binocular: right detections with no partner and not located
  int matched = 0;
  cv::Mat rectified_disparity;         // two-view: CV_32FC1 ROI disparity (rectified, +inf elsewhere)
  LocateTimings timings;
};

class FlowerLocator {
 public:
  static Expected<FlowerLocator> Create(const RectifiedStereo& stereo, const LocatorOptions& options);

  // Paper C: first / second view of the moved camera (CV_8UC3 BGR, the cameras' size). The
  // first view's detection runs on one core while the other rectifies the second view; then
  // the first view is rectified only around the flowers found. The detections are stored in
  // `detections` when it is given.
  Expected<LocateResult> LocateTwoView(const cv::Mat& first, const cv::Mat& second,
                                       DetectionResult* detections = nullptr);
  // The same with the first view's detections already made.
  Expected<LocateResult> LocateTwoView(const cv::Mat& first, const cv::Mat& second,
                                       const DetectionResult& first_detections);

  // Paper H: left / right views of the binocular head.
  // (Both views' detections on the two cores; stored in the pointers when given.)
  Expected<LocateResult> LocateBinocular(const cv::Mat& left, const cv::Mat& right,
                                         DetectionResult* left_detections = nullptr,
                                         DetectionResult* right_detections = nullptr);
  Expected<LocateResult> LocateBinocular(const cv::Mat& left, const cv::Mat& right,
                                         const DetectionResult& left_detections,
                                         const DetectionResult& right_detections);

  const RectifiedStereo& stereo() const { return stereo_; }
  // The detector options for each view: options().detector with that view's lens model (so
  // the detector's monocular growth axis is in the camera frame).
  const DetectorOptions& left_detector() const { return options_.detector; }
  const DetectorOptions& right_detector() const { return right_detector_; }
  const LocatorOptions& options() const { return options_; }

 private:
  FlowerLocator(const RectifiedStereo& stereo, const LocatorOptions& options, StereoMatcher matcher,
                StereoMatcher coarse_matcher, StereoMatcher two_view_matcher);

  // The rectified pair as the matcher passes read it: grey, and grey at half size.
  struct GreyPair {
    cv::Mat left, right, half_left, half_right;
  };
  // Makes `grey` from a rectified pair (BGR or grey), with the half-size pair when `half`.
  static Status MakeGreyPair(const cv::Mat& left, const cv::Mat& right, bool half, GreyPair& grey);

  // The full-size disparity of the rectified pair in each ROI (+inf elsewhere); ROIs without a
  // disparity range get one from the coarse pass over the pixels labelled with their id.
  // `grey`: the pair already in grey (and at half size), else converted here. `fine`: the
  // full-size matcher (nullptr: matcher_).
  Expected<cv::Mat> RoiDisparity(const cv::Mat& left, const cv::Mat& right, const cv::Mat& labels,
                                 std::vector<DisparityRoi> rois, const std::vector<int>& roi_ids,
                                 const GreyPair* grey = nullptr, StereoMatcher* fine = nullptr);
  // LocateTwoView on detections made; `rectified`: the second view rectified already (whole,
  // with its grey versions: right, grey.right, grey.half_right), else it is rectified here,
  // only around the ROIs; the first view is always rectified here, only around the ROIs.
  struct RectifiedPair {
    cv::Mat left, right;
    GreyPair grey;
  };
  Expected<LocateResult> LocateTwoViewDetected(const cv::Mat& first, const cv::Mat& second,
                                               const DetectionResult& detections, const RectifiedPair* rectified);
  // LocateBinocular on detections made; `rectified`: the whole pair rectified already (with its
  // grey versions, made beside the detections), else rectified and converted here.
  Expected<LocateResult> LocateBinocularDetected(const cv::Mat& left, const cv::Mat& right,
                                                 const DetectionResult& left_found, const DetectionResult& right_found,
                                                 const RectifiedPair* rectified);

  RectifiedStereo stereo_;
  LocatorOptions options_;
  StereoMatcher matcher_;
  StereoMatcher coarse_matcher_;  // half-size census WTA over the whole range
  StereoMatcher two_view_matcher_;  // matcher_'s options with two_view_run_in_px
  DetectorOptions right_detector_;
};

// The 2D detections of both views of a binocular pair, on the two cores: each view's
// frame-wide step on one, then both views' regions on both.
struct PairDetections {
  DetectionResult left;
  DetectionResult right;
};
Expected<PairDetections> DetectFlowersInPair(const cv::Mat& left, const cv::Mat& right,
                                             const DetectorOptions& left_options, const DetectorOptions& right_options);

// Growth axis from the petal ellipse (in the reference camera frame): tilted by
// acos(b / a) from the direction to the camera, towards the image arrow A -> B. NaN when the
// arrow is shorter than min_arrow_px and the tilt is not near 0.
Eigen::Vector3d EllipseGrowthAxis(const RectifiedStereo& stereo, const Eigen::Vector2d& pistil_px,
                                  const Eigen::Vector2d& centre_px, double tilt_deg, double min_arrow_px = 0.5);

// Robust plane through 3D points (iteratively reweighted least squares): unit normal and RMS
// distance of the inliers (mm). Errors: fewer than 3 points or a degenerate set.
struct PlaneFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms_mm = 0.0;
  int inliers = 0;
};
Expected<PlaneFit> FitPlaneRobust(const std::vector<Eigen::Vector3d>& points);

}  // namespace anthesis::vision
