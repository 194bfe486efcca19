// Growth orientation from the silhouette's second moments (beyond paper C's arrow A -> B).
//
// Why: a flower's petal whorl is n-fold symmetric about its growth axis (n >= 3), so the
// inertia tensor of its outline seen along the axis is isotropic. Tilting the flower by theta
// compresses the outline by cos(theta) along the projected axis, so the minor axis of the
// silhouette's second moments lies along the projected growth axis and b / a = cos(theta).
// The cup (petal cone) only shifts the outline along the axis, which adds to the along-axis
// moment and keeps the tensor's axes. Two corrections make this hold in a real camera:
//   - lens distortion: the contour is undistorted first;
//   - perspective: a disc seen off the optical axis projects elongated radially (1 / cos of
//     the off-axis angle, ~6 % at 20 deg, as large as a low tilt's signal), so the contour is
//     rotated into a virtual camera looking straight at the pistil (homography K R K^-1 that
//     brings A's ray onto the optical axis) and the moments are taken there.
// The minor axis gives the direction up to 180 deg; the side comes from where the silhouette's
// centroid (the petal ring) lies relative to A, and, when the outline is too round to carry
// a direction (low tilt), the arrow A -> B takes over, each weighted by its expected error.
// Occluded or merged outlines break the symmetry; the leftover 3rd/4th harmonics of the
// whitened outline measure that and lower the axis's weight.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"

namespace anthesis::vision {

struct GrowthAxisOptions {
  // Moments of the contour's convex hull (default) or of the contour itself. The hull bridges
  // the notches between petals, whose depth varies with each petal's width, and bites taken
  // out of the outline by an occluding leaf.
  bool convex_hull = true;
  // Contour points are the centres of the outermost flower pixels, about half a pixel inside
  // the true outline: the axis ratio is corrected for that.
  double edge_offset_px = 0.5;
  // Expected error of the axis direction, radians: axis_noise / (1 - (b/a)^2) for a
  // symmetric outline, grown by asymmetry_gain x the outline's asymmetry. Real petals differ
  // in length and width, which leaves some anisotropy in every flower (0.038 measured on
  // rendered cantaloupes whose petals vary by up to 13 % in length and 15 % in width).
  double axis_noise = 0.038;
  double asymmetry_gain = 8.0;
  // Expected error of the arrow A -> B across its direction, px (its angle error is this / |AB|).
  // Measured on clean, whole, tilted rendered flowers (dev seeds 2001-2060, 3001-3060): A is
  // within 0.2 px, B (petal-tip centre) scatters across the arrow by 1.0 px mean |.|, 1.7 px on
  // the flowers outside 5 deg (petal-length jitter moves every outline-based centre), so the
  // arrow is worth less than a 1.4 px sigma said: 2.0 was best of 0.8-10 (within 5 deg 44 ->
  // 48 %, mean 29.8 -> 29.9 deg).
  double keypoint_sigma_px = 2.0;
  // Expected error of the centroid's offset from A along the axis, px (the side's evidence).
  double sign_sigma_px = 0.8;

  Status Validate() const;
};

struct GrowthAxis {
  bool valid = false;             // false: degenerate outline (fewer than 5 points, no area)
  double orientation_deg = 0.0;   // image angle of the growth direction at A, [0, 360); NaN if unknown
  double sigma_deg = 180.0;       // its expected error
  double axis_deg = 0.0;          // image angle of the minor axis at A, [0, 180) (no side)
  double axis_sigma_deg = 180.0;  // expected error of axis_deg
  double axis_ratio = 1.0;        // b / a of the outline in the pistil-facing view, (0, 1]
  double tilt_deg = 0.0;          // acos(axis_ratio), [0, 90]
  double axis_side_deg = 0.0;     // image angle at A of the minor axis on the centroid's side, [0, 360)
  double centroid_offset_px = 0.0;  // |centroid - A| along the minor axis, view px
  double sign_confidence = 0.5;   // probability the side is right (centroid and B combined), [0.5, 1]
  double asymmetry = 0.0;         // 3rd + 4th harmonics of the whitened outline / its mean radius
  bool perspective = false;       // the camera model was used (undistortion + virtual view)
  // Unit growth axis A -> B in the camera frame (x right, y down, z forward), from the
  // orientation and tilt; only with a camera model (perspective = true).
  std::optional<cv::Vec3d> axis_in_camera;
  // How orientation_deg was obtained: "axis" (the minor axis, side from the centroid),
  // "fused" (axis and arrow combined), "arrow" (A -> B alone: the outline is too round or
  // too asymmetric, or the two disagree).
  const char* source = "arrow";
};

// contour: outer flower contour, image pixels (distorted image). pistil: A. arrow_end: the B
// of the arrow A -> B (NaN components or equal to A: no arrow). camera: the lens model of the
// image, or nullptr (moments taken in the image itself, no axis_in_camera).
GrowthAxis EstimateGrowthAxis(const std::vector<cv::Point>& contour, const cv::Point2d& pistil,
                              const cv::Point2d& arrow_end, const calibration::CameraModel* camera,
                              const GrowthAxisOptions& options);

}  // namespace anthesis::vision
