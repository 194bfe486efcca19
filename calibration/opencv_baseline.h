// Plain OpenCV, the way its samples calibrate (findChessboardCorners + cornerSubPix 11x11 +
// calibrateCamera): the yardstick reports and benchmarks compare the engine with, computed on
// the same views and folds.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/board_observation.h"
#include "calibration/camera_model.h"
#include "calibration/chessboard.h"

namespace anthesis::calibration {

struct OpenCvBaseline {
  CameraModel camera;
  double rms_px = 0.0;          // calibrateCamera's RMS over every corner
  double heldout_rms_px = 0.0;  // k-fold: calibrateCamera on k-1 folds, solvePnP on the held-out view
  int views = 0;
};

// calibrateCamera (CALIB_RATIONAL_MODEL for pinhole8, cv::fisheye::calibrate for fisheye)
// with default flags, and the same k-fold split as CrossValidate (view i in fold i % k).
Expected<OpenCvBaseline> PlainOpenCvCalibration(const std::vector<BoardObservation>& views, LensModel lens,
                                                int folds = 5);

// The corners OpenCV's calibration sample finds: findChessboardCorners (adaptive threshold,
// normalised image) and cornerSubPix with an 11x11 window.
Expected<ChessboardDetection> PlainOpenCvDetect(const cv::Mat& image, const ChessboardSpec& board);

}  // namespace anthesis::calibration
