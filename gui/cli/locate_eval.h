// Measuring 3D flower localisation against the simulated world's ground truth: rendered view
// pairs at known poses (robot/sim), the locator run on them (with the 2D detector, or with the
// true 2D key points to isolate the stereo stage), and per flower the errors the papers score.
// Shared by `anthesis bench locate` and the accuracy floors in the tests.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/camera_model.h"
#include "vision/flower_locator.h"
#include "vision/species.h"

namespace anthesis::cli {

struct LocateEvalOptions {
  vision::Species species = vision::Species::kCantaloupe;
  int scenes = 20;            // rendered pairs, seeds first_seed .. first_seed + scenes - 1
  uint64_t first_seed = 1;
  calibration::CameraModel camera = calibration::CameraModel::PaperC();
  // Cantaloupe (paper C): the camera's move between the views, in its own frame (mm).
  Eigen::Vector3d motion_in_camera_mm = Eigen::Vector3d(30.0, 0.0, 0.0);
  // Chrysanthemum (paper H): the binocular baseline (mm).
  double baseline_mm = 48.49;
  double depth_min_mm = 0.0;  // 0 = the species default (cantaloupe 200-370, chrysanthemum 150-600)
  double depth_max_mm = 0.0;
  bool with_detector = true;         // run the locator on the 2D detector's key points
  bool with_truth_keypoints = true;  // and on the true 2D key points (isolates the stereo stage)
  bool sensor_effects = true;    // noise, blur, vignetting (false: clean renders)
  vision::LocatorOptions locator;  // species and ranges are set from the above
  int threads = 0;                 // renderer threads (0 = all cores)

  Status Validate() const;
};

// One ground-truth flower of one scene and what the locator made of it.
struct FlowerOutcome {
  uint64_t seed = 0;
  int flower_id = 0;
  double depth_true_mm = 0.0;    // pistil z in the reference camera
  double tilt_true_deg = 0.0;
  double visible_fraction = 0.0;
  bool eligible = false;    // a fair target: mostly visible (both views for binocular), pistil seen
  bool detected = false;    // a detection was associated with it (both views for binocular)
  bool detected_left = false;   // the reference view's detector found it
  bool detected_right = false;  // binocular: the right view's detector found it
  std::string match_method = "none";  // binocular: centroid, dense or guided (vision::MatchMethodName)
  vision::LocateStatus status = vision::LocateStatus::kUnmatched;  // of that detection
  bool correct_match = false;  // binocular: the right partner is the same flower
  double pistil_px_error = std::nan("");  // |2D key point A used - true A|, px (reference view)
  Eigen::Vector3d error_mm = Eigen::Vector3d::Constant(std::nan(""));  // located - true pistil
  double depth_sigma_mm = std::nan("");                                  // the locator's own estimate
  double axis_error_deg = std::nan("");
  std::string axis_source = "none";
  std::string reason;  // the locator's, when not located
  bool success = false;  // cantaloupe: |dx|, |dy| < 3 mm and |dz| < 10 mm (paper C)
};

// One key-point source's run over the scenes.
struct LocateRun {
  std::vector<FlowerOutcome> flowers;
  std::vector<double> stereo_ms;  // per pair: rectification + disparity/matching + 3D
  std::vector<double> total_ms;   // per pair: the same plus 2D detection
  // The same as process CPU time (both threads): steadier than wall time on a shared machine.
  std::vector<double> stereo_cpu_ms;
  std::vector<double> total_cpu_ms;
  // Per pair, wall time of each stage (where the time goes): 2D detection (0 with true key
  // points), rectification, disparity / matching, 3D.
  std::vector<double> detect_ms;
  std::vector<double> rectify_ms;
  std::vector<double> disparity_ms;
  std::vector<double> locate_ms;
  int false_matches = 0;          // binocular: located pairs of two different flowers
  int false_guided_matches = 0;   // of those, made by guided matching
};

struct LocateEvalResult {
  int pairs = 0;
  std::optional<LocateRun> detector;  // with the 2D detector's key points
  std::optional<LocateRun> truth;     // with the true 2D key points
};

Expected<LocateEvalResult> RunLocateEval(const LocateEvalOptions& options, const Progress& progress = {});

// Summaries of a run (over eligible flowers unless said otherwise).
struct LocateSummary {
  int eligible = 0;
  int detected = 0;
  int located = 0;      // eligible and located (binocular: guided matching included)
  int guided = 0;       // of those, located by guided matching
  int located_undetected = 0;  // of those, not found by both detectors (guided matching)
  int successes = 0;    // cantaloupe criterion
  int correct_matches = 0;
  double success_rate = 0.0;           // successes / eligible
  double success_rate_detected = 0.0;  // successes among the detected / detected
  double matching_rate = 0.0;          // correct matches / eligible (binocular)
  double matching_rate_detected = 0.0;  // correct matches among those detected in both views / detected
  double median_axis_error_deg = std::nan("");
  double mean_abs_depth_error_mm = std::nan("");  // located flowers
  double median_stereo_ms = 0.0;
  double median_total_ms = 0.0;
  double median_stereo_cpu_ms = 0.0;
  double median_total_cpu_ms = 0.0;
  double median_detect_ms = 0.0;  // medians of the stages, each on its own
  double median_rectify_ms = 0.0;
  double median_disparity_ms = 0.0;
  double median_locate_ms = 0.0;
};
LocateSummary Summarise(const LocateRun& run, double depth_min_mm = -1e300, double depth_max_mm = 1e300);

}  // namespace anthesis::cli
