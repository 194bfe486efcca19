// What a calibration is worth, beyond its RMS: held-out error by k-fold cross-validation, the
// effect of removing each view, and how far a projected 3D point could be off anywhere in
// the image (the projection uncertainty map).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/board_observation.h"
#include "calibration/mono_calibration.h"

namespace anthesis::calibration {

struct HeldOutView {
  int input_index = -1;
  std::string name;
  int fold = 0;
  double rms_px = 0.0;  // RMS of every corner of the view, reprojected by the fold's camera
};

struct CrossValidation {
  int folds = 0;
  double heldout_rms_px = 0.0;  // over every corner of every held-out view (nothing rejected)
  double train_rms_px = 0.0;    // mean over folds of the training solves' inlier RMS
  std::vector<HeldOutView> views;  // in input order
};

// Calibrates on k-1 folds (view i is in fold i % k), poses each held-out view with the fold's
// intrinsics (PnP + refinement: 6 pose parameters, nothing else fitted to it) and measures its
// reprojection error. folds is clamped to the number of views; needs >= 4 views.
Expected<CrossValidation> CrossValidate(const std::vector<BoardObservation>& views, const SolveOptions& options,
                                        int folds = 5, const Progress& progress = {});

struct ViewRemovalEffect {
  int input_index = -1;
  std::string name;
  std::vector<double> intrinsics_change;  // solution without the view - with it, IntrinsicNames order
  double shift_sigmas = 0.0;  // that change in the full solve's covariance metric (Mahalanobis)
  double rms_change_px = 0.0;  // inlier RMS of the remaining views, without - with
};

// For each used view of `calibration` (solved from `views`): re-solve without it, warm-started
// from the full solution, same inlier corners. Sorted by shift_sigmas, largest first.
Expected<std::vector<ViewRemovalEffect>> ViewRemovalEffects(const std::vector<BoardObservation>& views,
                                                            const MonoCalibration& calibration,
                                                            const SolveOptions& options,
                                                            const Progress& progress = {});

struct UncertaintyMap {
  double working_distance = 300.0;  // depth of the 3D points, board units (mm)
  int cell_px = 20;                 // grid spacing in pixels
  // Worst-direction one-sigma reprojection uncertainty (pixels) at grid points: rows x cols
  // CV_64F, element (r, c) at pixel (c * cell_px, r * cell_px), clipped to the image.
  cv::Mat std_px;
  double centre_px = 0.0;  // at the image centre
  double mean_px = 0.0;    // over the grid
  double max_px = 0.0;     // worst grid point
};

// How many pixels the projection of a 3D point at `working_distance` (in front of each grid
// pixel) could be off, from the covariance of intrinsics and board poses. The camera frame is
// only defined through the boards, so each perturbed solution is re-anchored by the mean of
// its board poses before projecting (as mrcal does); without that, intrinsics-only propagation
// overstates the uncertainty and ignores the distance.
Expected<UncertaintyMap> ComputeUncertaintyMap(const MonoCalibration& calibration, double working_distance,
                                               int cell_px = 20);

}  // namespace anthesis::calibration
