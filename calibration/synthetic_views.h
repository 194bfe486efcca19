// Synthetic chessboard views with known truth: board poses that cover the image, their exact
// corner projections through a camera model (with Gaussian noise and outliers on demand), and
// an anti-aliased image renderer of the board. Used by the engine's self-tests, benchmarks and
// the "try it without a camera" mode; the scene renderer (robot/sim) draws richer scenes.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/board_observation.h"
#include "calibration/camera_model.h"
#include "calibration/chessboard.h"
#include "calibration/rigid3.h"
#include "calibration/stereo_calibration.h"

namespace anthesis::calibration {

struct SyntheticViewOptions {
  int view_count = 20;
  double corner_noise_px = 0.2;     // Gaussian sigma per axis added to the corners
  double max_tilt_deg = 45.0;       // board tilt out of the image plane, up to this
  double max_roll_deg = 20.0;       // in-plane rotation, up to this
  double min_fill = 0.4;            // board diagonal / image diagonal, smallest
  double max_fill = 0.8;            // largest
  double margin_px = 12.0;          // every corner stays this far inside the image
  double outlier_fraction = 0.0;    // fraction of corners displaced by outlier_px
  double outlier_px = 8.0;          // size of an outlier displacement
  uint64_t seed = 1;                // same seed, same views
  Status Validate() const;
};

struct SyntheticView {
  Rigid3 camera_from_board;                  // the true pose, board units
  std::vector<Eigen::Vector2d> true_corners_px;  // exact projections
  std::vector<char> is_outlier;              // corners displaced as outliers
  BoardObservation observation;              // noisy corners, as a detector would give
};

// Poses spread over the image (a jittered grid of target points, alternating tilt directions,
// varied distance) whose corners all project inside the image.
Expected<std::vector<SyntheticView>> MakeSyntheticViews(const CameraModel& camera, const ChessboardSpec& board,
                                                        const SyntheticViewOptions& options);

// Same poses with fresh noise (repeated trials of one scene).
std::vector<BoardObservation> ResampleNoise(const std::vector<SyntheticView>& views, double noise_px,
                                            uint64_t seed);

// Stereo pairs of one rig: the left views as MakeSyntheticViews places them, the right ones
// seen through right_from_left (a pair's right view is left out when a corner falls outside
// the right image). Same noise model on both.
Expected<std::vector<StereoPair>> MakeSyntheticStereoPairs(const CameraModel& left, const CameraModel& right,
                                                           const Rigid3& right_from_left, const ChessboardSpec& board,
                                                           const SyntheticViewOptions& options);

struct BoardRenderOptions {
  int supersampling = 3;          // samples per pixel axis
  double blur_sigma_px = 0.0;     // Gaussian blur after rendering (focus blur)
  double noise_sigma = 0.0;       // grey-level noise sigma
  double dark = 25.0;             // grey level of black squares
  double bright = 225.0;          // grey level of white squares and the board's white margin
  double background = 110.0;      // grey level around the board
  double margin_squares = 0.6;    // white margin around the squares, in squares
  uint64_t seed = 7;              // noise seed
};

// Renders the board seen from `camera_from_board` through the camera (distortion included):
// 8-bit grey, camera.width x camera.height. The true corners are camera.Project(pose * point).
Expected<cv::Mat> RenderBoardImage(const CameraModel& camera, const ChessboardSpec& board,
                                   const Rigid3& camera_from_board, const BoardRenderOptions& options = {});

}  // namespace anthesis::calibration
