// Cantaloupe stigma sphere (session 7): A moved from the dark blob FindPistil picks to the
// centre of the stigma sphere's outline, when a circle near A has a clearly stronger outline.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/keypoints.h"

namespace anthesis::vision {

// The cantaloupe stigma is a sphere, so its outline projects to a circle (radius 0.16-0.24
// petal radii in the renderer) whichever way the flower faces. Lit from one side, the stigma's
// shaded half, its cast shadow on the cup or the cup's shaded throat form the dark blob that
// FindPistil takes, and A lands 4-20 px from the sphere's centre; a lit stigma can be as
// bright as the petals around it. The sphere's silhouette, though, is an edge all the way
// round (the stigma brighter or darker than the cup behind it), which a shadow's outline or a
// crescent's is not: FindStigmaSphere searches circles near A for the one whose edge is
// strongest over most of its circumference.
struct StigmaSphereOptions {
  // Sphere radii searched, shares of the ellipse's semi-major axis (the renderer's stigma is
  // 0.16-0.24 petal radii; the ellipse of the notched outline is a little smaller than the
  // petal ring). A best circle at either end of the range is not the sphere (a shadow's
  // rim, a petal fold): A is not moved then.
  double min_radius_fraction = 0.14;
  double max_radius_fraction = 0.28;
  double reach_fraction = 0.45;       // centres searched within this share of the semi-major axis of A
  double blur_sigma_px = 1.0;         // Gaussian blur of the grey image before its gradient
  int rays = 32;                      // edge samples around each circle
  int candidates = 8;                 // circles of the Hough vote scored by the edge score
  // A circle's score is the mean of the weaker half of its |radial gradient| samples (an edge
  // must go most of the way round). The best circle replaces A when its score is at least
  // min_gain x the best circle's centred on A, and its centre is at least min_move_px from A
  // (a good A stays exactly where the dark blob put it). Chosen on dev seeds 2001-2100 and
  // 3001-3100 (docs/vision-2d.md, session 7): lower gains move more good pistils than bad.
  double min_gain = 3.0;
  double min_move_px = 2.0;
  // With a prior (session 10): a circle whose centre lies closer to the prior's centre B (the
  // petal-tip centre) than A does, by at least toward_centre_fraction x the semi-major axis,
  // needs only toward_centre_gain x the start's score. A stigma lit from one side casts its
  // shadow onto the cup away from the light, and that shadow (or the shaded throat beside the
  // sphere) is the darkest blob: A lands on it, 10-20 px off the sphere, whose lit outline
  // scores only 1.3-1.5x the shadow's rim. The sphere sits on the growth axis near B, the
  // shadow beside it. Dev seeds 2001-2100 / 3001-3100 (scratch count of detected pistils > 5 px
  // off, 30 in all before): gain 1.2 and 0.03: 26 (4 fixed: 2047 f3, 2099 f5, 3001 f1, 3068 f4;
  // 5 more moved by 0.7-3 px, none beyond 5 px); fraction 0: 27 (a flower 1.4 -> 8.1 px); 0.05:
  // 27; gain 1.3: 27. min_gain (or more) = off.
  double toward_centre_gain = 1.2;
  double toward_centre_fraction = 0.03;

  Status Validate() const;
};

struct StigmaSphere {
  bool moved = false;        // a circle beat the one about the starting A: centre is its centre
  cv::Point2d centre;        // the sphere's centre (the starting A when !moved), image px
  double radius_px = 0.0;    // the best circle's radius
  double score = 0.0;        // its edge score, grey levels per px
  double start_score = 0.0;  // the best score of a circle centred on the starting A
};

// image_bgr: the whole CV_8UC3 image; region_mask: the flower's CV_8UC1 mask cropped to roi;
// start: A from FindPistil; semi_major_px: the flower ellipse's semi-major axis (the scale).
// Circle centres must lie inside the flower mask and, with a prior, within its reach of the
// ring centre (as FindPistil's dark pixels).
Expected<StigmaSphere> FindStigmaSphere(const cv::Mat& image_bgr, const cv::Mat& region_mask, const cv::Rect& roi,
                                        const cv::Point2d& start, double semi_major_px,
                                        const StigmaSphereOptions& options,
                                        const std::optional<PistilPrior>& prior = std::nullopt);

}  // namespace anthesis::vision
