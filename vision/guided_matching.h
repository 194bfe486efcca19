// Guided matching of a feature that only one view's detector found (beyond paper H): the
// feature's patch is searched for along its epipolar line in the other rectified view, over
// the disparity range, by zero-mean normalised cross-correlation of the colour patch. The best
// place must be clearly better than any other place on the line: a repeated pattern (a second
// peak nearly as good) is reported ambiguous and a weak best peak unmatched, never guessed.
// The constraints between matches (uniqueness, disparity gradient) are the caller's, as for
// the centroid matches (vision/stereo_matching.h).
#pragma once

#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/stereo_matching.h"

namespace anthesis::vision {

// Which way the other view's point lies on the rectified epipolar line.
enum class EpipolarDirection {
  kLeftToRight,  // the feature is in the left view: x_right = x_left - d
  kRightToLeft,  // the feature is in the right view: x_left = x_right + d
};

struct GuidedMatchOptions {
  double patch_scale = 1.6;     // patch half-size = this times the feature's radius ...
  int min_half_patch_px = 6;    // ... kept within these (px)
  int max_half_patch_px = 20;
  int row_tolerance_px = 2;     // rows searched above and below the epipolar line
  double min_score = 0.8;       // the best NCC must reach this
  double ambiguity_margin = 0.05;  // another peak within this of the best: ambiguous
  double min_patch_stddev = 4.0;   // grey levels: a flatter patch has nothing to match

  Status Validate() const;
};

struct GuidedMatch {
  MatchStatus status = MatchStatus::kUnmatched;
  double disparity_px = std::nan("");  // x_left - x_right, subpixel (kMatched only)
  Eigen::Vector2d other_px = Eigen::Vector2d::Constant(std::nan(""));  // the match in the other view (kMatched)
  double score = std::nan("");         // best NCC along the line
  double second_score = std::nan("");  // best NCC of the other peaks (NaN: no other peak)
  std::string reason;                  // why unmatched or ambiguous
};

// reference / other: rectified views (CV_8UC1 or CV_8UC3, one size and type); point_px: the
// feature in the reference view (rectified px); radius_px: its size (e.g. the stamen's);
// [min_disparity_px, max_disparity_px]: the disparity range searched. Errors only for bad
// input; a feature that cannot be matched is a GuidedMatch with status kUnmatched.
Expected<GuidedMatch> GuidedEpipolarMatch(const cv::Mat& reference, const cv::Mat& other, const Eigen::Vector2d& point_px,
                                          double radius_px, double min_disparity_px, double max_disparity_px,
                                          EpipolarDirection direction, const GuidedMatchOptions& options = {});

}  // namespace anthesis::vision
