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
// An outline that asymmetric (a leaf or a neighbour has bitten it, or it holds a second flower)
// moves the moments, the ellipse and the petal tips alike, so then the direction comes from an
// outline model anchored at A instead (FitAnchoredOutline): the pistil is the one key point
// those leave in place, and the ring lies round it with its centre a little beyond A along the
// axis, so the intact arc alone fixes the model.
#pragma once

#include <limits>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"

namespace anthesis::vision {

// The outline model of FitAnchoredOutline, in the frame of its points: an ellipse of semi-axes
// R (across the axis) and R cos(tilt) (along it) centred at anchor + c R sin(tilt) e, with e the
// growth direction: a petal ring of radius R round the axis through the pistil, its centre
// beyond the pistil by c R along the axis (the cup), seen tilted. Fitted with a capped loss so
// the arc an occluder hides (or a second flower's outline) does not pull it.
struct AnchoredOutlineOptions {
  // Cap of the loss of a point's radial residual |r / R - 1| (points farther off count this
  // much: bitten chords, a neighbour's petals, notches between petals).
  double residual_cap = 0.10;
  // Largest tilt searched, degrees (beyond ~75 deg the ring is a sliver).
  double max_tilt_deg = 72.0;
  // Largest ring-centre offset c searched, share of R (the ring stands 0.2-0.45 R above the
  // stigma in the rendered and paper C flowers).
  double max_centre_offset = 0.4;
  // Step of the coarse search over direction and tilt, degrees; the best point of each side of
  // the axis is then refined by a halving pattern search down to fine_step_deg. 12 deg (session
  // 11; 6 before) evaluates 420 instead of 1,560 grid points: dev seeds 2001-2100 + 3001-3100
  // mean error 20.78 -> 19.98 deg, within 5 deg 47.8 -> 47.4 %, the fit's instructions -73 %
  // together with the early exit of hypotheses that cannot win.
  double coarse_step_deg = 12.0;
  // Direction (and tilt) step of the last refinement round, degrees (each round halves the step,
  // starting from half the coarse step: 6, 3, 1.5, 0.75, 0.375).
  double fine_step_deg = 0.375;
  // Polygon vertices are weighted by half their two edges' lengths, at most this many px, so a
  // long chord of the hull (a bite bridged) gives its two ends no extra weight.
  double max_vertex_weight_px = 3.0;

  Status Validate() const;
};

struct AnchoredOutline {
  bool valid = false;               // false: fewer than 5 points or no spread round the anchor
  double direction_deg = 0.0;       // growth direction in the points' frame, [0, 360)
  double tilt_deg = 0.0;            // [0, max_tilt_deg]
  double radius_px = 0.0;           // R
  double centre_offset = 0.0;       // c, [0, max_centre_offset]
  double cost = 0.0;                // mean capped loss per unit weight, [0, cap^2]
  double opposite_cost = 0.0;       // the best cost with the direction on the other side of the axis
  double inlier_share = 0.0;        // weight share of the points within the cap
};

// outline: a closed polygon (e.g. a convex hull), any frame; anchor: the pistil A in that frame.
AnchoredOutline FitAnchoredOutline(const std::vector<cv::Point2d>& outline, const cv::Point2d& anchor,
                                   const AnchoredOutlineOptions& options);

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
  // When the outline's asymmetry is above this, the direction is the anchored outline model's
  // (FitAnchoredOutline on the hull in the pistil-facing view) instead of the moments fused with
  // the arrow. Infinity = never (the detector uses it for cantaloupes only).
  double anchored_above_asymmetry = 0.15;
  AnchoredOutlineOptions anchored;  // that fit
  // ... used only when the points lie on the model (mean capped loss below this; a whole
  // flower's hull gives ~0.001, one the model cannot explain the cap's 0.01) and the other side
  // of the axis fits worse by more than anchored_min_side_margin (else the moments and arrow
  // decide as before). Dev seeds 2001-2100, 3001-3100: mean error 25.8 deg without the model,
  // 23.7 with it on every asymmetric outline, 21.4 with these two checks.
  double anchored_max_cost = 0.004;
  double anchored_min_side_margin = 0.0;
  // Expected error of the anchored model's direction, degrees (its sigma_deg).
  double anchored_sigma_deg = 25.0;
  // The anchored model's tilt also replaces the moments' (tilt_deg, axis_ratio, axis_in_camera).
  bool anchored_tilt = true;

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
  // The anchored outline model (run when the asymmetry is above anchored_above_asymmetry;
  // anchored.valid = false otherwise), its direction as an image angle at A, [0, 360), NaN when
  // not run. It gives orientation_deg (source "anchored") only when it passes the two checks.
  AnchoredOutline anchored;
  double anchored_deg = std::numeric_limits<double>::quiet_NaN();
  // How orientation_deg was obtained: "axis" (the minor axis, side from the centroid),
  // "fused" (axis and arrow combined), "arrow" (A -> B alone: the outline is too round or
  // too asymmetric, or the two disagree), "anchored" (the anchored outline model: the outline
  // is too asymmetric for the moments).
  const char* source = "arrow";
};

// contour: outer flower contour, image pixels (distorted image). pistil: A. arrow_end: the B
// of the arrow A -> B (NaN components or equal to A: no arrow). camera: the lens model of the
// image, or nullptr (moments taken in the image itself, no axis_in_camera).
GrowthAxis EstimateGrowthAxis(const std::vector<cv::Point>& contour, const cv::Point2d& pistil,
                              const cv::Point2d& arrow_end, const calibration::CameraModel* camera,
                              const GrowthAxisOptions& options);

}  // namespace anthesis::vision
