// Single-camera calibration: OpenCV's calibrateCamera (or fisheye::calibrate) for the initial
// estimate, then a Ceres bundle adjustment over intrinsics, distortion and every board pose
// with a robust loss and iterative rejection of outlier corners, and the parameter covariance.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/board_observation.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"

namespace anthesis::calibration {

enum class RobustLoss { kNone, kHuber, kCauchy };
const char* RobustLossName(RobustLoss loss);  // "none", "huber", "cauchy"
Expected<RobustLoss> ParseRobustLoss(const std::string& name);

struct SolveOptions {
  LensModel lens = LensModel::kPinhole5;
  RobustLoss loss = RobustLoss::kHuber;  // robust loss while outlier corners are being found
  double loss_scale_px = 1.0;            // residual (pixels) where the robust loss stops being quadratic
  int max_outlier_rounds = 4;            // solve-then-reject rounds before the final solve
  double outlier_sigmas = 4.5;           // a corner is an outlier beyond this many robust sigmas
  double min_outlier_threshold_px = 0.5;  // corners closer than this are never outliers
  double min_view_inlier_fraction = 0.6;  // a view keeping fewer of its corners is dropped
  int max_iterations = 100;               // per Ceres solve
  bool compute_covariance = true;         // parameter standard deviations (Ceres covariance)
  // The rational model's numerator and denominator nearly cancel (k1 ~ k4, ...) unless the
  // views reach far into a wide field of view, so its coefficients wander without changing
  // the projection. A weak zero-mean prior with this sigma on k4 k5 k6 keeps them finite and
  // their covariance defined; 0 switches it off. Pinhole8 only.
  double rational_prior_sigma = 1.0;
  int num_threads = 2;                    // Ceres threads

  Status Validate() const;
};

// Names of the intrinsics block entries: fx fy cx cy, then the lens model's coefficients
// (k1 k2 p1 p2 k3 [k4 k5 k6] or fisheye k1..k4).
std::vector<std::string> IntrinsicNames(LensModel lens);

struct ParameterEstimate {
  std::string name;                  // "fx", "k1", "rx_deg", "tx_mm", ...
  double value = 0.0;                // pixels for fx fy cx cy, unitless for distortion
  double std_dev = std::nan("");     // one sigma from the covariance; NaN when not determined
};

struct ViewResidual {
  int input_index = -1;                      // index in the solver's input views
  std::string name;
  Rigid3 camera_from_board;                  // board pose, board units
  double rms_px = 0.0;                       // RMS reprojection error of its inlier corners
  double max_px = 0.0;                       // largest inlier error
  int corner_count = 0;
  int inlier_count = 0;
  std::vector<Eigen::Vector2d> residuals_px;  // observed - projected, every corner
  std::vector<char> inlier;                   // 1 = used in the final solve
};

struct RejectedView {
  int input_index = -1;
  std::string name;
  std::string reason;  // one line: why the view was left out
};

struct MonoCalibration {
  CameraModel camera;
  std::vector<ParameterEstimate> intrinsics;  // in IntrinsicNames order, with std devs
  // Joint covariance of [intrinsics block, pose of views[0] (angle-axis rad, translation),
  // pose of views[1], ...]; empty when not computed. Scaled by residual_sigma_px^2.
  Eigen::MatrixXd covariance;
  double residual_sigma_px = 0.0;  // per-axis corner noise estimated from the fit
  std::vector<ViewResidual> views;         // the views used, in input order
  std::vector<RejectedView> rejected_views;
  double rms_px = 0.0;      // RMS over inlier corners (the solved objective)
  double rms_all_px = 0.0;  // RMS over every corner of the used views, outliers included
  int corners_used = 0;
  int corners_rejected = 0;
  double initial_rms_px = 0.0;  // RMS of OpenCV's initial estimate
  std::string initial_method;   // "cv::calibrateCamera", "cv::fisheye::calibrate", ...
  int outlier_rounds = 0;
  int ceres_iterations = 0;
  std::string covariance_note;  // why std devs are missing, when they are
  double solve_ms = 0.0;

  // Std dev of a named intrinsic ("fx"), NaN if unknown.
  double StdDev(const std::string& name) const;
};

// Calibrates one camera from board views. Views with too few usable corners, collinear
// corners or corners that disagree with the rest are left out with a reason (rejected_views);
// fewer than 3 usable views is an error. Cancellable through `progress`.
Expected<MonoCalibration> CalibrateMono(const std::vector<BoardObservation>& views,
                                        const SolveOptions& options = {},
                                        const Progress& progress = {});

// The board pose of one view under fixed intrinsics (PnP, then a Ceres refinement).
Expected<Rigid3> EstimateBoardPose(const CameraModel& camera, const BoardObservation& view);

// observed - projected for every corner of a view under a camera and pose (NaN behind the camera).
std::vector<Eigen::Vector2d> ReprojectionResiduals(const CameraModel& camera,
                                                   const Rigid3& camera_from_board,
                                                   const BoardObservation& view);

// RMS of residual norms, over the entries where mask is non-zero (all when mask is empty).
double RmsOf(const std::vector<Eigen::Vector2d>& residuals, const std::vector<char>& mask = {});

}  // namespace anthesis::calibration
