// Cantaloupe (session 9): fused flowers split by their petal colour. Each flower has its own
// petal colour (a pale flower beside a saturated one, a slightly more orange one beside a
// lemon one), in the renderer and in greenhouses, so a fused region whose petal pixels fall
// into two clearly separated colour clusters is cut along the colour boundary even when the
// second flower's pistil is hidden, lit pale or not dark (no pistil seed) and there is no neck
// (no distance peak).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct ColourSplitOptions {
  // The petal pixels (HSV value >= min_value) are clustered in two by 2-means on
  // (saturation, hue_weight x hue) on OpenCV's 8-bit HSV scales (hue 0-180, saturation 0-255),
  // computed in float. The renderer's and greenhouses' flowers differ most in saturation (pale
  // 0.45-0.62 against 0.7-0.95) and by a few degrees of hue. Dev seeds 2001+/3001+ (100 scenes
  // each; scratch count of flowers undetected or A > 5 px off / extra detections; the defaults
  // but this and min_share 0.15): hue_weight 2: 17 + 22 / 32 + 49; 4: 17 + 21 / 33 + 49.
  double hue_weight = 4.0;
  int min_value = 64;  // darker pixels (pistil, throat shadow, background spill) are not clustered
  // Least Fisher separation (m1 - m0)^2 / (v0 + v1) of the two clusters along the line through
  // their centres: a single flower's unimodal colour spread cut at its median gives about 3.5.
  // Dev (as above, min_share 0.15): 5: 17 + 21 / 36 + 49; 6: 17 + 21 / 33 + 49; 8: 18 + 23 / 31 + 48.
  double min_separation = 6.0;
  // Each part holds at least this share of the region's pixels, (0, 0.5]. Dev: 0.15: 17 + 21 /
  // 33 + 49; 0.1: 15 + 21 / 35 + 49 (a small flower in a region of three).
  double min_share = 0.1;
  int open_px = 2;          // radius of the opening that clears speckle from each cluster, 0-10
  // A part whose filled outline holds more than this share of the other part is a ring around
  // it (a single flower's throat is more saturated than its petal tips), not a neighbour, [0, 1].
  double max_nested = 0.3;
  // Cost (session 10): most regions that reach the split are one flower (dev: 58 of 693 were
  // split), whose unimodal colour spread gives a separation of about 3.5. The 2-means is
  // first run on every pretest_stride-th sample; a region whose subsample separation is below
  // pretest_share x min_separation is not split and the full clustering is skipped.
  // pretest_stride 1 = no pretest (session 9).
  int pretest_stride = 4;
  double pretest_share = 0.75;  // [0, 1]

  Status Validate() const;
};

struct ColourSplit {
  std::vector<cv::Mat> parts;  // two 0/255 masks of the region mask's size; empty = not split
  double separation = 0.0;     // the clusters' Fisher separation (0 when not clustered; the
                               // subsample's when the pretest ended it)
  double share = 0.0;          // the smaller cluster's share of the clustered pixels
};

// region_mask: CV_8UC1 0/255 mask of one region, roi: its rectangle in image_bgr (CV_8UC3).
// The two clusters' largest connected cores (after the opening) take the rest of the region by
// geodesic distance inside it (8-neighbour steps), so dark pixels go to the flower around them.
// Not split (parts empty) when the clusters are not separated enough, a part is too small, or
// one part encloses the other.
ColourSplit SplitByColour(const cv::Mat& image_bgr, const cv::Mat& region_mask, const cv::Rect& roi,
                          const ColourSplitOptions& options);

}  // namespace anthesis::vision
