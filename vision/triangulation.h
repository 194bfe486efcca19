// Depth and 3D points from rectified disparity (paper H eq 9, paper C eq 21), their
// uncertainty, and the baseline a wanted depth accuracy needs.
//
// Rectified coordinates: both views share the focal length f (px) and principal point
// (cx, cy); the right view sits `baseline_mm` along +x of the left one, so a point at depth Z
// appears at x_right = x_left - d with d = f * b / Z. Points come out in the rectified left
// camera frame (x right, y down, z forward), in mm.
#pragma once

#include <string>

#include <Eigen/Core>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct RectifiedRig {
  double focal_px = 833.42;  // f of the rectified views, px
  double cx = 316.25;        // principal point of the rectified views, px
  double cy = 241.62;
  double baseline_mm = 20.0;  // distance between the two optical centres, mm (> 0)

  Status Validate() const;  // finite, f > 0, b > 0
};

// z = f * b / d (mm) for d > 0 px; NaN otherwise.
double DepthFromDisparity(const RectifiedRig& rig, double disparity_px);
// d = f * b / z (px) for z > 0 mm; NaN otherwise.
double DisparityFromDepth(const RectifiedRig& rig, double depth_mm);

// X = b (x_l - cx) / d, Y = b (y_l - cy) / d, Z = b f / d. Errors: invalid rig, a disparity
// that is not positive (the point would be at or behind infinity), non-finite input.
Expected<Eigen::Vector3d> TriangulateRectified(const RectifiedRig& rig, const Eigen::Vector2d& left_px,
                                               double disparity_px);
Expected<Eigen::Vector3d> TriangulateRectified(const RectifiedRig& rig, const Eigen::Vector2d& left_px,
                                               const Eigen::Vector2d& right_px);

// The point's left-image position and disparity (inverse of TriangulateRectified).
struct RectifiedObservation {
  Eigen::Vector2d left_px;
  double disparity_px = 0.0;
};
Expected<RectifiedObservation> ProjectRectified(const RectifiedRig& rig, const Eigen::Vector3d& point_mm);

// First-order covariance (mm^2) of a triangulated point from independent errors of the left
// image position (sigma_pixel_px, each axis), the disparity (sigma_disparity_px) and the
// baseline calibration (sigma_baseline_mm).
struct TriangulationErrors {
  double sigma_pixel_px = 0.5;
  double sigma_disparity_px = 0.2;
  double sigma_baseline_mm = 0.0;
};
Expected<Eigen::Matrix3d> TriangulationCovariance(const RectifiedRig& rig, const Eigen::Vector2d& left_px,
                                                  double disparity_px, const TriangulationErrors& errors);

// Depth uncertainty at depth z: sigma_z = z^2 / (f b) * sigma_d (mm).
double DepthSigma(const RectifiedRig& rig, double depth_mm, double sigma_disparity_px);

// The baseline that gives a wanted depth accuracy at a working distance, for a mission to ask
// the gantry for: b = z^2 sigma_d / (f sigma_z), the smallest that meets the accuracy (a
// smaller baseline keeps views alike and occlusions small), checked against the disparity
// search range at the near end and the overlap of the two views.
struct BaselineRequest {
  double working_distance_mm = 300.0;   // depth the accuracy is wanted at
  double depth_accuracy_mm = 2.0;       // wanted 1-sigma depth error at that distance
  double disparity_precision_px = 0.15;  // 1-sigma disparity error of the matcher
  double focal_px = 833.42;
  int image_width_px = 640;
  double nearest_distance_mm = 0.0;     // nearest depth to cover (0 = the working distance)
  int max_disparity_px = 127;           // disparity search limit of the matcher
  double object_width_mm = 60.0;        // must appear whole in both views
  double max_baseline_mm = 0.0;         // travel limit of the gantry (0 = none)

  Status Validate() const;
};

struct BaselineChoice {
  double baseline_mm = 0.0;        // recommended baseline
  double required_mm = 0.0;        // what the accuracy alone asks for
  double max_allowed_mm = 0.0;     // the tightest upper limit (disparity range, overlap, travel)
  std::string limited_by;          // "disparity range", "view overlap", "gantry travel"
  bool feasible = false;           // required_mm <= max_allowed_mm
  double disparity_px = 0.0;       // at the working distance with the recommended baseline
  double depth_sigma_mm = 0.0;     // at the working distance with the recommended baseline
  double near_disparity_px = 0.0;  // at the nearest distance
};
Expected<BaselineChoice> ChooseBaseline(const BaselineRequest& request);

}  // namespace anthesis::vision
