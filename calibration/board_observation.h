// One view of a calibration board: the detected image corners and the board points they are.
// The input every solver (mono, stereo, rig, hand-eye) takes.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/chessboard.h"

namespace anthesis::calibration {

struct BoardObservation {
  std::string name;                          // image file or "view 3", for reports
  cv::Size image_size;                       // of the image the corners were found in, pixels
  std::vector<Eigen::Vector2d> corners_px;   // detected corners, pixels (OpenCV convention)
  std::vector<Eigen::Vector3d> board_points;  // the same corners on the board plane (z = 0), board units

  // Same counts, at least 4 points, finite values, a positive image size.
  Status Validate() const;

  static BoardObservation FromCorners(std::string name, cv::Size image_size,
                                      const std::vector<cv::Point2f>& corners,
                                      const ChessboardSpec& board);
};

// Corners as OpenCV types, for OpenCV calls.
std::vector<cv::Point2f> CornersCv(const BoardObservation& view);
std::vector<cv::Point3f> BoardPointsCv(const BoardObservation& view);

}  // namespace anthesis::calibration
