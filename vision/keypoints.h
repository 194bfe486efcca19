// Paper C's key points and growth orientation (section 3.2; ALGORITHMS.md C2): the pistil
// point A (the darker centre inside the petals), the AMS ellipse of the petal contour with its
// centre B, the growth orientation as the image angle of the arrow A -> B, and the tilt of the
// flower plane from the ellipse's axis ratio (cos(tilt) ~ b / a).
//
// Image angles: degrees, measured from the +u axis (right) towards +v (down), i.e. clockwise
// on screen, in [0, 360) for directions and [0, 180) for axes.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct PistilOptions {
  double blur_sigma_px = 1.0;        // Gaussian blur of the grey ROI before thresholding
  double window_fraction = 0.6;      // half-width of the local petal-mean window, share of the
                                     // flower's equivalent radius sqrt(area / pi)
  double darker_by = 14.0;           // grey levels a pistil pixel lies below the local petal mean
  double darker_fraction = 0.1;      // ... or this share of that mean, whichever is smaller
                                     // (shaded flowers have less contrast in grey levels)
  int boundary_px = 2;               // band along the flower outline left out (mixed pixels)
  int open_radius_px = 1;            // erode/dilate of the thresholded pistil mask
  int min_area_px = 4;               // smallest pistil candidate
  double max_area_fraction = 0.3;    // largest pistil candidate, share of the flower area
  double max_offset_fraction = 0.8;  // candidates farther from the flower centroid than this
                                     // share of the flower radius are not the pistil
  // How the pistil is picked among the candidates: paper C's most circular one, or the best
  // score = circularity x contrast x closeness to the flower centre (a shadow on a far petal
  // can be round too, but it is off-centre and faint).
  bool most_circular = false;
  // The score's terms: contrast^contrast_power x exp(-offset^2 / closeness_width), offset in
  // flower radii from the flower centroid (or the prior's centre). Session 11: the detector
  // uses a wider closeness and a stronger contrast for cantaloupe flowers without petal tips
  // (DetectorOptions::untipped_pistil_*), whose centroid is off their pistil.
  double closeness_width = 0.18;  // > 0
  double contrast_power = 1.0;    // [0, 4]
  // Refine A to the centre of a circle fitted to the stigma's outline (the strongest dark-to-
  // bright step along rays from the blob), so a stigma lit on one side is not located by its
  // shaded half only.
  bool refine_circle = true;
  // Largest stigma circle the refinement may fit, share of the flower's equivalent radius (the
  // dark blob can be only the shaded half of a stigma lit from one side).
  double max_stigma_radius_fraction = 0.45;
  // Blobs less circular than this are a stigma merged with a shadow or a dark fold: A starts
  // from the centre of the blob's largest inscribed disc instead of its centroid (0 = never).
  double inscribed_below_circularity = 0.8;
  // Session 11: blobs less circular than this are the stigma merged with the shaded throat or
  // a shaded petal (a large, ragged blob whose inscribed disc lies in the shade): A starts from
  // the blob's darkest part instead, its pixels at or below the core_quantile of the blob's
  // grey levels, opened, the largest piece's inscribed disc (the stigma's shaded half is the
  // darkest thing in the flower). 0 = never (paper C; the detector sets it for cantaloupes,
  // DetectorOptions::pistil_core_below_circularity).
  double core_below_circularity = 0.0;  // [0, 1]
  double core_quantile = 0.25;          // (0, 1)

  Status Validate() const;
};

struct PistilResult {
  bool found = false;
  cv::Point2d point;               // A: centre of the chosen contour (u, v), px
  double circularity = 0.0;        // 4 pi area / perimeter^2 of that contour, 1 = a disc
  double area_px = 0.0;            // its area
  double contrast = 0.0;           // 1 - blob mean / surrounding petal mean (grey), 0..1
  double score = 0.0;              // circularity x contrast x closeness to the flower centre
  bool refined = false;            // A is the centre of the fitted stigma circle
  std::vector<cv::Point> contour;  // its outline, image coordinates
};

// Where the pistil can be, when the petal ring is known: A lies on the growth axis below the
// ring centre B, so in the image it is within the arrow's reach of B (|AB| = ring offset x
// sin(tilt), at most about a third of the petal radius). Dark pixels farther away are shaded
// petals or cast shadows; a dark blob that joins the stigma to them is cut at that reach.
struct PistilPrior {
  cv::Point2d centre;      // B (u, v), image px
  double radius_px = 0.0;  // the reach: dark pixels beyond it are not searched
};

// image_bgr: the whole CV_8UC3 image. region_mask: CV_8UC1 0/255 mask of one flower, cropped
// to roi (roi inside the image, region_mask.size() == roi.size()). Every dark blob that passes
// the size and offset limits, most circular first (paper C takes the first). With a prior,
// only dark pixels within its reach count and the offset is measured from its centre.
Expected<std::vector<PistilResult>> FindPistilCandidates(const cv::Mat& image_bgr, const cv::Mat& region_mask,
                                                         const cv::Rect& roi, const PistilOptions& options,
                                                         const std::optional<PistilPrior>& prior = std::nullopt);

// The most circular candidate (found = false when there is none).
Expected<PistilResult> FindPistil(const cv::Mat& image_bgr, const cv::Mat& region_mask,
                                  const cv::Rect& roi, const PistilOptions& options,
                                  const std::optional<PistilPrior>& prior = std::nullopt);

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

struct PetalTips {
  std::vector<cv::Point2d> tips;  // one per petal, image coordinates
  cv::Point2d centre;             // their mean: for a regular whorl of n petals this is the
                                  // projection of the petal-ring centre, free of the petal-size
                                  // jitter and cup depth that move the silhouette's centre
};

// The tips of an n-petal whorl (n >= 3) on a petal contour: the contour is unwarped by its
// ellipse into a near circle, the n-fold harmonic of its radius gives the petal directions,
// and each tip is the outermost contour point within window_deg of one. Fails (nullopt) when
// a tip is missing or much shorter than the others (an occluded or folded petal), or when
// the petals are not roughly evenly spaced.
// recentre_passes: the tips are searched again about their own centre this many times. The
// silhouette's ellipse centre lies 3-4 px short of the ring centre along the growth axis (the
// cup: the petal tips sit below the ring, the outer cup wall widens the near side), and a blunt
// tip's outermost point slides along its arc with the centre it is measured from; the tips'
// centre is ~1.5 px closer (dev seeds 2001-2060, 3001-3060: pistils > 3 px off 22 -> 21,
// orientation within 5 deg +1 point).
std::optional<PetalTips> FindPetalTips(const std::vector<cv::Point>& contour, const EllipseFit& ellipse,
                                       int petals = 5, double window_deg = 20.0,
                                       double min_tip_ratio = 0.8, int recentre_passes = 1);

enum class OrientationMethod {
  kArrow,  // paper C: the image angle of A -> B
  kFused,  // A -> B combined with the ellipse's minor axis: a tilted petal ring projects to an
           // ellipse whose minor axis lies along the projected growth axis, so the axis fixes
           // the direction up to 180 deg and A -> B picks the side. Each estimate is weighted by
           // its expected error: keypoint_sigma_px / |AB| and axis_sigma_px / (a - b) radians.
};

struct OrientationOptions {
  OrientationMethod method = OrientationMethod::kArrow;
  double keypoint_sigma_px = 0.7;  // kFused: typical error of A and B combined, px
  double axis_sigma_px = 0.35;     // kFused: typical error of the fitted a - b, px
  // kFused: when the two estimates disagree by more than this many combined sigmas, the
  // ellipse is not a tilted ring (a bitten outline): keep A -> B alone.
  double max_disagreement_sigmas = 3.0;

  Status Validate() const;
};

struct OrientationEstimate {
  double orientation_deg = 0.0;  // [0, 360); NaN when A == B and no axis is usable
  double sigma_deg = 0.0;        // expected error of the estimate
};

// Growth orientation of a flower from its pistil point A and petal ellipse (centre B).
OrientationEstimate EstimateOrientation(const cv::Point2d& pistil, const EllipseFit& ellipse,
                                        const OrientationOptions& options);

// Intersection over union of the filled ellipse and a region mask cropped to roi, in [0, 1].
double EllipseRegionIoU(const EllipseFit& ellipse, const cv::Mat& region_mask, const cv::Rect& roi);

}  // namespace anthesis::vision
