// The Ceres bundle adjustment of one camera (intrinsics + one pose per view), shared by the
// mono solve, leave-one-out, cross-validation and the report. Private to calibration/.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/board_observation.h"
#include "calibration/internal/pose_params.h"
#include "calibration/mono_calibration.h"

namespace anthesis::calibration::internal {

struct MonoBundleState {
  LensModel lens = LensModel::kPinhole5;
  std::vector<double> intrinsics;  // [fx, fy, cx, cy, distortion...]
  std::vector<PoseBlock> poses;    // camera_from_board per view (same indexing as the views)
  // Weight (pixels per unit coefficient) of a zero-mean prior on the rational model's
  // denominator terms k4 k5 k6; 0 = none. See SolveOptions::rational_prior_sigma.
  double rational_prior_weight = 0.0;
};

// Which corners take part: masks[v][c] != 0 uses corner c of view v; active[v] uses view v.
struct CornerSelection {
  std::vector<std::vector<char>> masks;
  std::vector<char> active;

  static CornerSelection All(const std::vector<BoardObservation>& views);
  int ActiveViewCount() const;
  int CornerCount() const;
};

struct BundleSettings {
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale_px = 1.0;
  int max_iterations = 100;
  int num_threads = 2;
  bool fix_intrinsics = false;
  const Progress* progress = nullptr;  // for cancellation and progress
  double progress_from = 0.0;          // the fraction range this solve reports in
  double progress_to = 1.0;
  std::string stage = "bundle adjustment";
};

struct BundleOutcome {
  int iterations = 0;
  double final_cost = 0.0;  // 0.5 * sum of squared (robustified) residuals
  bool cancelled = false;
};

// Solves in place. Errors: Ceres found no usable solution, or bad input.
Expected<BundleOutcome> SolveMonoBundle(const std::vector<BoardObservation>& views,
                                        const CornerSelection& selection,
                                        const BundleSettings& settings, MonoBundleState* state);

// Covariance of [intrinsics, poses of the active views in order], unscaled ((J^T J)^-1).
Expected<Eigen::MatrixXd> MonoBundleCovariance(const std::vector<BoardObservation>& views,
                                               const CornerSelection& selection,
                                               const MonoBundleState& state, int num_threads);

// Residuals of one view under a state.
std::vector<Eigen::Vector2d> ViewResiduals(const BoardObservation& view, const MonoBundleState& state,
                                           int view_index);

CameraModel CameraOf(const MonoBundleState& state, cv::Size image_size);

// Ceres writes warnings through glog (rank-deficient steps, covariance failures) that we
// report as values instead; keep them off the user's terminal.
void QuietCeresLogging();

}  // namespace anthesis::calibration::internal
