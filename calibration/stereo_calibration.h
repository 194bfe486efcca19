// Stereo calibration: each camera on its own views, OpenCV's stereoCalibrate for the relative
// pose, then a joint Ceres refinement of both cameras' intrinsics, every board pose and the
// right-from-left pose with covariance; rectification and its epipolar error.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/board_observation.h"
#include "calibration/camera_model.h"
#include "calibration/mono_calibration.h"
#include "calibration/rigid3.h"

namespace anthesis::calibration {

// One moment of the stereo rig: the board as each camera saw it (either may be missing).
struct StereoPair {
  std::string name;
  std::optional<BoardObservation> left;
  std::optional<BoardObservation> right;
};

// Rectifying rotations and projections (OpenCV's stereoRectify outputs, CV_64F).
struct Rectification {
  cv::Mat r1;  // 3x3, left camera -> rectified left
  cv::Mat r2;  // 3x3
  cv::Mat p1;  // 3x4, rectified left projection
  cv::Mat p2;  // 3x4, P2(0, 3) = -f * baseline
  cv::Mat q;   // 4x4 disparity-to-depth
};

struct EpipolarStats {
  int points = 0;          // corners seen by both cameras
  double median_px = 0.0;  // |y_left - y_right| after rectification
  double mean_px = 0.0;
  double rms_px = 0.0;
  double p95_px = 0.0;
  double max_px = 0.0;
};

struct PairResidual {
  int input_index = -1;
  std::string name;
  double left_rms_px = std::nan("");   // joint solution, inlier corners; NaN when not seen
  double right_rms_px = std::nan("");
};

struct StereoCalibration {
  MonoCalibration left_alone;   // each camera calibrated on its own views (its report)
  MonoCalibration right_alone;
  CameraModel left;             // after the joint refinement
  CameraModel right;
  std::vector<ParameterEstimate> left_intrinsics;   // joint values and std devs
  std::vector<ParameterEstimate> right_intrinsics;
  Rigid3 right_from_left;       // point_in_right = right_from_left * point_in_left, board units
  // rx ry rz (angle-axis, degrees), tx ty tz (board units), baseline (board units), with std devs.
  std::vector<ParameterEstimate> pose;
  double rms_px = 0.0;          // joint inlier RMS over both cameras
  double opencv_rms_px = 0.0;   // cv::stereoCalibrate's RMS (intrinsics fixed) of the start
  int pairs_used = 0;           // pairs where both cameras saw the board
  std::vector<PairResidual> pairs;
  std::vector<RejectedView> rejected_pairs;
  Rectification rectification;
  EpipolarStats epipolar;       // on the calibration corners, rectified with the joint cameras
  std::string covariance_note;
  double solve_ms = 0.0;
};

// Needs >= 3 pairs seen by both cameras and >= 3 views per camera; both cameras share the
// lens model of `options`.
Expected<StereoCalibration> CalibrateStereo(const std::vector<StereoPair>& pairs, const SolveOptions& options = {},
                                            const Progress& progress = {});

// OpenCV's stereoRectify (fisheye::stereoRectify for fisheye), zero disparity at infinity;
// alpha = 0 keeps only valid pixels, 1 keeps every source pixel.
Expected<Rectification> ComputeRectification(const CameraModel& left, const CameraModel& right,
                                             const Rigid3& right_from_left, double alpha = 0.0);

struct RectificationMaps {
  cv::Mat left_x, left_y, right_x, right_y;  // CV_32FC1 maps for cv::remap, camera size
};
Expected<RectificationMaps> ComputeRectificationMaps(const CameraModel& left, const CameraModel& right,
                                                     const Rectification& rectification);

// A distorted pixel of `camera` mapped into the rectified image given by r (3x3) and p (3x4).
Eigen::Vector2d RectifyPixel(const CameraModel& camera, const cv::Mat& r, const cv::Mat& p, const Eigen::Vector2d& pixel);

// |y_left - y_right| of rectified corresponding corners of every pair seen by both cameras.
EpipolarStats MeasureEpipolarError(const CameraModel& left, const CameraModel& right, const Rectification& rectification,
                                   const std::vector<StereoPair>& pairs);

}  // namespace anthesis::calibration
