// Flower instances: the connected regions of a cleaned flower mask, filtered by area, each
// with its bounding box, area, centroid and outer contour.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct RegionOptions {
  int min_area_px = 120;             // smaller regions are specks or far flowers, not targets
  double max_area_fraction = 0.95;   // larger regions (share of the image) are a failed mask
  bool drop_border_touching = false; // drop regions cut by the image border (partial flowers)

  Status Validate() const;
};

struct FlowerRegion {
  int label = 0;                   // value of this region in RegionSet::labels (1..N)
  cv::Rect bbox;                   // pixels, image coordinates
  int area_px = 0;                 // pixel count
  cv::Point2d centroid;            // mean pixel position (u, v), px
  std::vector<cv::Point> contour;  // outer boundary, image coordinates, every boundary pixel
  bool touches_border = false;     // the region reaches the image edge
};

struct RegionSet {
  cv::Mat labels;                     // CV_32SC1, 0 = background, region label otherwise
  std::vector<FlowerRegion> regions;  // in label order, after filtering
};

// mask: CV_8UC1, non-zero = flower (8-connected regions).
Expected<RegionSet> ExtractFlowerRegions(const cv::Mat& mask, const RegionOptions& options);

// 0/255 mask of one region, cropped to roi (a rectangle inside the image).
cv::Mat RegionMask(const RegionSet& set, int label, const cv::Rect& roi);

// Splits a region (CV_8UC1 0/255 mask) into one part per seed point (coordinates in the
// mask's frame): a watershed on the distance to the outline, flooded from the seeds, so the
// cuts run along the narrow necks where flowers touch. Returns one 0/255 mask per seed (the
// mask's size); a seed outside the region gets an empty part.
std::vector<cv::Mat> SplitBySeeds(const cv::Mat& region_mask, const std::vector<cv::Point2d>& seeds);

// Splits a region into one part per seed when each seed knows its flower's size (a
// chrysanthemum's stamen disc is a fixed share of its flower): every pixel goes to the seed
// with the smallest geodesic distance inside the region divided by that seed's radius
// (radii > 0, px). Touching white flowers overlap without a neck, so the distance-transform
// watershed lets the largest flower flood its smaller neighbours; this flood does not.
// Returns one 0/255 mask per seed (the mask's size); a seed outside the region gets an empty part.
std::vector<cv::Mat> SplitBySizedSeeds(const cv::Mat& region_mask, const std::vector<cv::Point2d>& seeds,
                                       const std::vector<double>& radii);

// Centres of the flowers fused into one region, found without looking at the image: the
// significant maxima of the distance to the outline. Two touching flowers give two maxima
// joined by a neck (a saddle of the distance); a maximum counts when it rises above the
// saddle that joins it to a higher one by at least max(min_rise_px, min_rise_fraction x its
// height), is at least min_peak_px deep and at least min_peak_ratio of the highest maximum
// (petal lobes and ragged edges give shallow bumps that do not qualify). Returns the maxima
// in the mask's frame, highest first (one point for a single blob, none for an empty mask).
struct DistancePeakOptions {
  double min_peak_px = 4.0;
  double min_peak_ratio = 0.35;
  double min_rise_px = 2.0;
  double min_rise_fraction = 0.4;
};
std::vector<cv::Point2d> FindDistancePeaks(const cv::Mat& region_mask, const DistancePeakOptions& options = {});

// A FlowerRegion (bbox, area, centroid, outer contour) for a 0/255 part mask whose top-left
// pixel sits at `offset` in the image. Returns false for an empty part.
bool DescribeRegion(const cv::Mat& part_mask, const cv::Point& offset, int label, FlowerRegion* region);

}  // namespace anthesis::vision
