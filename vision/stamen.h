// Chrysanthemum stamens (paper H, sections 3.1-3.2; ALGORITHMS.md H1-H2): the high-saturation
// class of the S-channel fast FCM, cleaned up, split into connected regions, each with its
// centroid (eq 5: the mean of its pixel coordinates), the feature the stereo matcher pairs.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/fcm.h"
#include "vision/stage_timings.h"

namespace anthesis::vision {

enum class StamenSource {
  kFcm,         // paper H: the highest class of the fast FCM on HSV saturation
  kYellowness,  // yellowness above a level (robust when green leaves are as saturated as stamens)
};

struct StamenOptions {
  StamenSource source = StamenSource::kFcm;
  FcmOptions fcm;                 // kFcm: c = 3, m = 1.8, eps = 0.001 (paper H)
  int min_yellowness = 60;        // kYellowness: level above which a pixel is stamen
  int open_radius_px = 1;         // opening of the stamen mask (morphological clean-up)
  int min_area_px = 6;            // smaller stamen regions are noise
  // With a flower mask: stamen pixels are also taken up to this far outside it where they are
  // yellow (yellowness > min_yellowness). A shaded or half-hidden yellow centre is often left
  // out of the white petal mask, its petals falling apart around it. 0 = only inside the mask.
  int outside_reach_px = 6;

  Status Validate() const;
};

struct StamenRegion {
  cv::Point2d centroid;  // mean pixel position (u, v), px (paper H eq 5)
  int area_px = 0;
  cv::Rect bbox;
};

struct StamenResult {
  cv::Mat mask;                      // CV_8UC1 0/255 stamen pixels after clean-up
  std::vector<StamenRegion> regions; // connected stamen regions, largest first
  std::vector<double> fcm_centres;   // kFcm: ascending saturation centres
  int fcm_iterations = 0;
  StageTimings timings;              // "saturation", "cluster", "regions" (ms)
};

// image_bgr: CV_8UC3. within: empty (paper H: cluster the whole image), or a CV_8UC1 mask of
// the same size, e.g. the flower mask: stamens must lie inside it, and the FCM clusters only
// its pixels (so green leaves as saturated as the stamens cannot join the stamen class).
Expected<StamenResult> FindStamens(const cv::Mat& image_bgr, const cv::Mat& within,
                                   const StamenOptions& options);

}  // namespace anthesis::vision
