// Robust disparity (and so depth) of an image region, e.g. a flower's pistil: the median of
// the valid disparities inside the region after rejecting outliers, with an uncertainty from
// their spread and number (paper C takes the depth of one pixel; a region is steadier).
#pragma once

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct RegionDepthOptions {
  double outlier_mad_factor = 3.0;   // reject |d - median| > factor * 1.4826 * MAD ...
  double min_outlier_band_px = 0.5;  // ... but never closer than this to the median
  double disparity_floor_px = 0.05;  // smallest sigma reported (residual subpixel bias)
  double correlated_pixels = 25.0;   // neighbouring disparities share their matching window:
                                     // count this many pixels as one independent sample
  int min_valid_pixels = 3;          // fewer valid pixels in the region: an error

  Status Validate() const;
};

struct RegionDisparity {
  double disparity_px = 0.0;  // median of the inliers
  double sigma_px = 0.0;      // 1-sigma uncertainty of that median
  double spread_px = 0.0;     // 1.4826 * MAD of the inliers (pixel-to-pixel scatter)
  int region_pixels = 0;      // pixels in the mask
  int valid_pixels = 0;       // ... with a finite disparity
  int inliers = 0;            // ... kept after outlier rejection
};

// disparity: CV_32FC1 (+inf invalid); mask: CV_8UC1 of the same size, region where != 0.
// Errors: size/type mismatch, an empty region, too few valid disparities in it.
Expected<RegionDisparity> RobustRegionDisparity(const cv::Mat& disparity, const cv::Mat& mask,
                                                const RegionDepthOptions& options = {});

}  // namespace anthesis::vision
