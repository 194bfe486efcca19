// Coverage of the views held so far: ROS camera_calibration's X / Y / Size / Skew bars, a heat
// map of where corners have been seen, whether a new view adds anything, and which pose to
// show next (a region of the image, a distance or a tilt).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/chessboard.h"
#include "calibration/view_quality.h"

namespace anthesis::calibration {

// Where and how a board sits in a view; x, y, size, skew are ROS camera_calibration's.
struct ViewMetrics {
  double x = 0.0;     // board centre across the image, 0 = left, 1 = right (board size discounted)
  double y = 0.0;     // 0 = top, 1 = bottom
  double size = 0.0;  // sqrt(board area / image area)
  double skew = 0.0;  // 0 = the board's corner angle is 90 degrees, 1 = 45 degrees off
  double tilt_x_deg = 0.0;  // from ViewQuality: > 0 top edge farther away
  double tilt_y_deg = 0.0;  // > 0 right edge farther away
};

ViewMetrics ComputeViewMetrics(const std::vector<cv::Point2f>& corners, const ChessboardSpec& board,
                               cv::Size image_size, const ViewQuality& quality);

struct CoverageOptions {
  int heat_cols = 16;  // heat-map cells across the image
  int heat_rows = 12;  // and down
  // A view is new when its distance (sum of |dx| |dy| |dsize| |dskew| + |dtilt| / 90 deg) to
  // every held view reaches this (ROS uses 0.2 on the first four).
  double min_view_distance = 0.2;
  // Spread of each metric over the held views that fills its bar (ROS's ranges).
  double x_range = 0.7;
  double y_range = 0.7;
  double size_range = 0.4;
  double skew_range = 0.5;
  double tilt_goal_deg = 25.0;  // each tilt direction wants a view at least this tilted
  int recommended_views = 15;   // views after which coverage alone can declare "enough"

  Status Validate() const;
};

struct CoverageBar {
  std::string name;       // "X", "Y", "Size", "Skew"
  double min = 0.0;       // smallest value held
  double max = 0.0;       // largest
  double progress = 0.0;  // 0..1, (max - min) / range
};

struct PoseHint {
  enum class Kind { kShowBoard, kMoveToRegion, kCloser, kFarther, kTilt, kMoreViews, kEnough };
  Kind kind = Kind::kShowBoard;
  std::string text;     // "Move the board to the top left of the image"
  cv::Rect2d region;    // for kMoveToRegion: the image region to fill, in [0, 1] image units
  double tilt_x_deg = 0.0;  // for kTilt: the tilt wanted (one of the two is non-zero)
  double tilt_y_deg = 0.0;
};

// Not thread-safe: the session owns one and serialises access.
class CoverageTracker {
 public:
  CoverageTracker(cv::Size image_size, CoverageOptions options = {});

  void Add(const ViewMetrics& metrics, const std::vector<cv::Point2f>& corners);
  void Clear();
  int size() const { return static_cast<int>(metrics_.size()); }

  // Distance to the nearest held view (infinity when none), and whether that is enough.
  double DistanceToNearest(const ViewMetrics& metrics) const;
  bool IsNovel(const ViewMetrics& metrics) const { return DistanceToNearest(metrics) >= options_.min_view_distance; }

  std::vector<CoverageBar> Bars() const;  // X, Y, Size, Skew
  // Corners seen per cell, heat_rows x heat_cols CV_32F.
  const cv::Mat& HeatMap() const { return heat_; }
  double CoveredFraction() const;  // cells with at least one corner
  PoseHint NextPose() const;

 private:
  cv::Size image_size_;
  CoverageOptions options_;
  std::vector<ViewMetrics> metrics_;
  cv::Mat heat_;
};

}  // namespace anthesis::calibration
