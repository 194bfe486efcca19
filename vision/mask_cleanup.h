// Morphological clean-up of a binary flower mask: opening removes specks, closing bridges
// small gaps inside a flower, hole filling adds the darker pistil or stamen disc that a
// threshold on the petals leaves out, and small components are dropped.
#pragma once

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct MaskCleanupOptions {
  int open_radius_px = 1;     // radius of the elliptical opening element; 0 = no opening
  int close_radius_px = 2;    // radius of the elliptical closing element; 0 = no closing
  bool fill_holes = true;     // fill regions of background enclosed by flower
  double max_hole_fraction = 0.25;  // holes larger than this share of the image stay open
  int min_area_px = 0;        // drop components smaller than this many pixels; 0 = keep all

  Status Validate() const;
};

// mask: CV_8UC1, non-zero = flower. Returns a CV_8UC1 mask with values 0 / 255.
Expected<cv::Mat> CleanMask(const cv::Mat& mask, const MaskCleanupOptions& options);

// Fills enclosed holes (background not connected to the image border) of a 0/255 mask, in
// place; holes above max_hole_px pixels are left open.
void FillHoles(cv::Mat& mask, double max_hole_px);

// Removes 8-connected components with fewer than min_area_px pixels from a 0/255 mask.
void RemoveSmallComponents(cv::Mat& mask, int min_area_px);

// Fills the holes that a closing with a disc of close_radius_px would enclose: background
// regions inside a ring of flower that is nearly but not quite closed (a dark pistil or disc
// at the edge of the petals). The closing itself is not kept: only the holes are added.
// mask: CV_8UC1 0/255, modified in place.
void FillNearlyEnclosedHoles(cv::Mat& mask, int close_radius_px);

// primary | every 8-connected component of secondary that touches primary (within 1 px).
// Both CV_8UC1 0/255 of the same size; returns a new mask.
cv::Mat AddTouchingComponents(const cv::Mat& primary, const cv::Mat& secondary);

// The 8-connected components of mask that contain at least one non-zero pixel of marker.
cv::Mat KeepComponentsContaining(const cv::Mat& mask, const cv::Mat& marker);

}  // namespace anthesis::vision
