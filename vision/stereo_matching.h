// Matching features between rectified left and right images (paper H, section 3.2): stamen
// centroids paired under the epipolar constraint (|y_l - y_r| within a tolerance), uniqueness
// (one to one) and the disparity-gradient limit tau(A, B) <= 1 between matched pairs.
// Features that find no partner are reported unmatched; those with more than one equally good
// partner are reported ambiguous, never guessed.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct StereoFeature {
  Eigen::Vector2d centroid_px;  // rectified pixel coordinates
  double area_px = 0.0;         // region area (0 = unknown: no size check)
  // Rectified rows of the region's top and bottom edges (NaN = unknown: the centroid rule only).
  double top_px = std::numeric_limits<double>::quiet_NaN();
  double bottom_px = std::numeric_limits<double>::quiet_NaN();
};

struct FeatureMatchOptions {
  double epipolar_tolerance_px = 2.0;  // |y_l - y_r| allowed (paper H saw up to 1.33 px)
  double min_disparity_px = 0.5;       // from the farthest working distance
  double max_disparity_px = 1e9;       // from the nearest working distance
  double max_disparity_gradient = 1.0;  // tau(A, B) limit between matched pairs
  double max_area_ratio = 0.0;          // larger / smaller area allowed (0 = no size check)
  // A disc part hidden in one view (a petal of a flower in front) moves its centroid across
  // the epipolar line by up to about its radius, while its unhidden edge stays on the line.
  // Two features whose centroids are farther apart than epipolar_tolerance_px are still
  // candidates when their top rows or their bottom rows agree within epipolar_tolerance_px
  // and the centroids lie within this share of the larger feature's radius sqrt(area / pi)
  // (needs top_px / bottom_px and areas). 0 = the centroid rule only (paper H). Measured in
  // docs/vision-2d.md (session 7, binocular matching).
  double part_hidden_row_fraction = 1.0;
  int max_exhaustive_features = 7;      // per group of competing features (1..10); larger
                                        // groups keep only mutually unique pairs

  Status Validate() const;
};

// tau(A, B) = |D| / S with D = (a_xl - a_xr) - (b_xl - b_xr) (the matching parallax, eq 7)
// and S = sqrt(((dxl + dxr) / 2)^2 + (a_y - b_y)^2) (the cyclopean separation, eq 6 with its
// sign typo corrected); on one row this is 2 |dxl - dxr| / |dxl + dxr| (eq 8). Infinite for
// coincident pairs with different disparities.
double DisparityGradient(const Eigen::Vector2d& a_left, const Eigen::Vector2d& a_right, const Eigen::Vector2d& b_left,
                         const Eigen::Vector2d& b_right);

enum class MatchStatus { kMatched, kUnmatched, kAmbiguous };
const char* MatchStatusName(MatchStatus status);  // "matched", "unmatched", "ambiguous"

struct FeatureMatch {
  MatchStatus status = MatchStatus::kUnmatched;
  int right = -1;                // matched right feature (kMatched only)
  double disparity_px = 0.0;     // x_l - x_r (kMatched only)
  double epipolar_error_px = 0.0;  // y_l - y_r (kMatched only)
  std::vector<int> candidates;   // right features that passed epipolar, range and size checks
  std::string reason;            // why unmatched or ambiguous
  // kAmbiguous because several assignments are equally consistent (a tie), not because the
  // group had too many competing features to resolve.
  bool tie = false;
};

struct FeatureMatchResult {
  std::vector<FeatureMatch> left;  // one per left feature, in input order
  std::vector<int> right_match;    // per right feature: the matched left feature or -1
  int matched = 0;
  int unmatched = 0;
  int ambiguous = 0;
};

Expected<FeatureMatchResult> MatchStereoFeatures(const std::vector<StereoFeature>& left,
                                                 const std::vector<StereoFeature>& right,
                                                 const FeatureMatchOptions& options = {});

}  // namespace anthesis::vision
