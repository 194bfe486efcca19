// Paper C's key points and growth orientation (section 3.2; ALGORITHMS.md C2): the pistil
// point A (the darker centre inside the petals), the AMS ellipse of the petal contour with its
// centre B, the growth orientation as the image angle of the arrow A -> B, and the tilt of the
// flower plane from the ellipse's axis ratio (cos(tilt) ~ b / a).
//
// Image angles: degrees, measured from the +u axis (right) towards +v (down), i.e. clockwise
// on screen, in [0, 360) for directions and [0, 180) for axes.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct PistilOptions {
  double blur_sigma_px = 1.0;        // Gaussian blur of the grey ROI before thresholding
  double window_fraction = 0.6;      // half-width of the local petal-mean window, share of the
                                     // flower's equivalent radius sqrt(area / pi)
  double darker_by = 14.0;           // grey levels a pistil pixel lies below the local petal mean
  int boundary_px = 2;               // band along the flower outline left out (mixed pixels)
  int open_radius_px = 1;            // erode/dilate of the thresholded pistil mask
  int min_area_px = 4;               // smallest pistil candidate
  double max_area_fraction = 0.3;    // largest pistil candidate, share of the flower area
  double max_offset_fraction = 0.8;  // candidates farther from the flower centroid than this
                                     // share of the flower radius are not the pistil

  Status Validate() const;
};

struct PistilResult {
  bool found = false;
  cv::Point2d point;               // A: centre of the chosen contour (u, v), px
  double circularity = 0.0;        // 4 pi area / perimeter^2 of that contour, 1 = a disc
  double area_px = 0.0;            // its area
  std::vector<cv::Point> contour;  // its outline, image coordinates
};

// image_bgr: the whole CV_8UC3 image. region_mask: CV_8UC1 0/255 mask of one flower, cropped
// to roi (roi inside the image, region_mask.size() == roi.size()).
Expected<PistilResult> FindPistil(const cv::Mat& image_bgr, const cv::Mat& region_mask,
                                  const cv::Rect& roi, const PistilOptions& options);

struct EllipseFit {
  cv::Point2d centre;         // B (u, v), px
  double semi_major_px = 0.0;  // a
  double semi_minor_px = 0.0;  // b <= a
  double angle_deg = 0.0;      // image angle of the major axis, [0, 180)
};

enum class EllipsePoints {
  kContour,     // every point of the petal contour (paper C)
  kConvexHull,  // the contour's convex hull: ignores notches between petals and bites taken
                // out of the outline by an occluding leaf
};

// AMS ellipse (cv::fitEllipseAMS) of a contour with at least 5 points.
Expected<EllipseFit> FitPetalEllipse(const std::vector<cv::Point>& contour,
                                     EllipsePoints points = EllipsePoints::kContour);

// Image angle of the arrow from a to b, [0, 360). NaN when a == b.
double OrientationDeg(const cv::Point2d& a, const cv::Point2d& b);

// Tilt of the flower plane from the ellipse: acos(b / a) in degrees, [0, 90].
double TiltDeg(const EllipseFit& ellipse);

// Smallest absolute difference between two directions, degrees in [0, 180].
double AngleDifferenceDeg(double a_deg, double b_deg);

// Intersection over union of the filled ellipse and a region mask cropped to roi, in [0, 1].
double EllipseRegionIoU(const EllipseFit& ellipse, const cv::Mat& region_mask, const cv::Rect& roi);

}  // namespace anthesis::vision
