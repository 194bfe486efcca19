// The 2D flower detector: segmentation -> flower instances -> per flower the pistil point A,
// the AMS ellipse with centre B, growth orientation (arrow A -> B), tilt, a score, and for
// chrysanthemums the stamen centroid. One call per frame; no state between calls.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "vision/colour_split.h"
#include "vision/flower_regions.h"
#include "vision/growth_axis.h"
#include "vision/keypoints.h"
#include "vision/segmentation.h"
#include "vision/species.h"
#include "vision/stage_timings.h"
#include "vision/stamen.h"
#include "vision/stigma_sphere.h"

namespace anthesis::vision {

// Splitting of touching flowers that segmentation fused into one region (paper C's failure
// case 1): a region one ellipse fits badly and that holds two or more pistils (cantaloupe) or
// stamen discs (chrysanthemum), or two or more flower-sized bulges joined by necks, is cut by
// a watershed flooded from them (SplitBySeeds).
struct SplitOptions {
  bool enabled = true;
  double max_ellipse_iou = 0.85;      // regions fitted better than this are one flower
  // Chrysanthemum: the same for stamen-seeded regions; 1 = every region is searched for seeds
  // (a small flower on a large one's rim barely changes the ellipse fit). Dev seeds 2001-2060 /
  // 3001-3060: 0.85 -> 1 recall +2 / +6 flowers, precision unchanged.
  double max_stamen_ellipse_iou = 1.0;
  double min_seed_circularity = 0.7;  // cantaloupe: pistil candidates that count as seeds
  double min_seed_area_ratio = 0.25;  // seeds have at least this share of the largest seed's area
  // Chrysanthemum stamen discs: their area follows the flower's (depth 200-370 mm and size
  // spread: ratios of 1:10 and more in one bed), so a small flower fused to a large one keeps
  // its seed. Dev seeds 1-30: 0.25 -> 0.05 raised recall 0.798 -> 0.832, precision 0.837 -> 0.845.
  double min_stamen_seed_area_ratio = 0.05;
  // Chrysanthemum: stamen seeds share the region by geodesic distance over their disc radius
  // (SplitBySizedSeeds) instead of the distance-transform watershed, which lets a large
  // flower flood the small ones it overlaps (white petals on white petals, no neck).
  bool sized_stamen_flood = true;
  double min_seed_separation = 0.5;   // seeds closer than this share of the region's equivalent
                                      // radius sqrt(area / pi) are one seed
  // Chrysanthemum: stamen seeds closer than this many radii of the larger disc are one seed
  // (instead of the rule above, which in a bed of many flowers merges neighbours' seeds);
  // 0 = the rule above.
  double min_stamen_seed_separation = 1.5;
  // Seeds from the region's shape as well (FindDistancePeaks): two or more significant maxima
  // of the distance to the outline (flowers joined by a neck) split the region even when
  // fewer than two pistils are seen (a pistil hidden in shade or lost to a fold).
  bool distance_peaks = true;
  DistancePeakOptions peaks;
  // Cantaloupe (session 8): pistil seeds share the region by geodesic distance over each seed's
  // depth in the region (its distance to the outline, about its flower's inner radius:
  // SplitBySizedSeeds) instead of the distance-transform watershed, in which the seed that sits
  // deepest floods a neighbour fused to it without a neck. false = the watershed (sessions 1-7).
  bool sized_pistil_flood = true;
  // Cantaloupe (session 8): when neither the round pistils nor the distance peaks give two
  // seeds, dark blobs within these looser limits are tried as seeds (a stigma whose blob merged
  // with its shadow is not round; a small flower's pistil lies far from the fused region's
  // centroid). That split is kept only when its parts fit their AMS ellipses at least as well as
  // the whole region does (area-weighted IoU >= the region's + loose_min_iou_gain).
  bool loose_pistil_seeds = true;
  double loose_seed_circularity = 0.2;      // least circularity of a loose seed's blob, [0, 1]
  double loose_seed_contrast = 0.25;        // least PistilResult::contrast of its blob, [0, 1]
  double loose_seed_offset_fraction = 1.2;  // PistilOptions::max_offset_fraction for loose seeds
  double loose_min_iou_gain = 0.0;          // see above, [-1, 1]
  // Cantaloupe (session 8): the parts of a split region are split again (their own seeds, the
  // same rules) up to this many levels in all, for three or more fused flowers; 1 = one split
  // (sessions 1-7). At most 4.
  int max_split_depth = 2;
  // Cantaloupe (session 9): when no seeds split the region (or the loose seeds' split was not
  // kept), its petal pixels are split by colour (SplitByColour: two well separated colour
  // clusters, side by side). The split is kept only when its parts fit their AMS ellipses at
  // least as well as the whole region does (area-weighted IoU >= the region's +
  // colour_min_iou_gain). Tried on regions whose whole-region ellipse IoU is below
  // colour_max_ellipse_iou (at least max_ellipse_iou's regions; above it, only the colour split
  // is tried). false = sessions 1-8. Dev seeds 2001+/3001+ (100 scenes each; scratch count of
  // flowers undetected or A > 5 px off / extra detections): off 23 + 27 / 29 + 46; on with gain
  // 0 and limit 0.85: 19 + 24 / 32 + 49; limit 0.9: 18 + 24 / 32 + 49; gain -0.05: 17 + 21 /
  // 33 + 49 (an occluded part is cut straight, its ellipse fits it less well); gain -0.1: no
  // better, more extra; with ColourSplitOptions' min_share 0.1: 15 + 21 / 35 + 49.
  bool colour_split = true;
  ColourSplitOptions colour;
  double colour_min_iou_gain = -0.05;   // [-1, 1]
  double colour_max_ellipse_iou = 0.9;  // [0, 1]
  // Cantaloupe (session 10): a part of a colour split in which the detector finds no pistil
  // (FlowerDetection::pistil_found false) is dropped: a shaded petal or a rim of the flower
  // beside it, not a flower of its own (every part dropped: the region is described whole).
  // Dev (bench vision, seeds 2001 / 3001): precision 376/417 -> 376/414, 373/431 -> 372/428.
  bool colour_drop_pistilless = true;

  Status Validate() const;
};

struct DetectorOptions {
  Species species = Species::kCantaloupe;
  SegmentationOptions segmentation;  // method `best` by default
  RegionOptions regions;             // area filter of flower instances
  PistilOptions pistil;              // paper C's pistil search (cantaloupe; chrysanthemum fallback)
  // Cantaloupe (sessions 7-8): A moved to the stigma sphere's outline centre (FindStigmaSphere)
  // when the dark blob FindPistil took is less circular than this: a round blob is the stigma
  // itself, a crescent, cast shadow or shaded throat is not (dev seeds 2001-2100 / 3001-3100:
  // pistils > 5 px off 17 / 21 -> 15 / 19; the same as searching every flower, for fewer
  // searches). 0 = never, above 1 = every flower (session 7's tag canta-v7).
  double stigma_sphere_below_circularity = 0.85;
  StigmaSphereOptions stigma_sphere;  // the search
  // Cantaloupe (session 11): whether the sphere search also runs for flowers without petal
  // tips (no PistilPrior). Without the ring centre it cannot tell the sphere from a shaded
  // petal fold or the flower's rim: on dev seeds 2001-2100 / 3001-3100 its moves there were
  // 1 better (4.5 -> 0.9 px) and 5 worse (one good pistil 4.2 -> 12.0 px, 2025 f2).
  bool untipped_stigma_sphere = false;
  // Cantaloupe (session 11): the pistil score of flowers without petal tips
  // (PistilOptions::closeness_width, contrast_power). These are mostly partly hidden or
  // bitten flowers whose region centroid lies far off the pistil, where a small faint fold
  // near the centroid outscored the stigma (2057 f1, 3033 f5). Dev seeds 2001-2100 /
  // 3001-3100, scratch count of detected pistils > 8 px off (about 3 mm): 22 -> 20 with
  // 0.5 / 2, no pistil made worse; 0.18 / 1 = the whole-flower score.
  double untipped_pistil_closeness_width = 0.5;  // > 0
  double untipped_pistil_contrast_power = 2.0;   // [0, 4]
  // Cantaloupe (session 11): PistilOptions::core_below_circularity of the pistil search (A
  // from the darkest part of a ragged blob: the stigma merged with the shaded throat or a
  // shaded petal, 3011 f3, 3091 f2); 0 = the whole blob's inscribed disc (sessions 1-10).
  double pistil_core_below_circularity = 0.5;  // [0, 1]
  // Chrysanthemum stamens: yellowness (session 7; dev seeds 3001-3060: binocular matching
  // 93.0 -> 95.6 %, false matches 12 -> 4): the S-channel FCM's top class of paper H also takes
  // in shaded, saturated petal pixels, so a "stamen" grows over the petals and its centroid
  // moves off the disc. StamenSource::kFcm is paper H's step (the detect command's fcm methods).
  StamenOptions stamen = [] {
    StamenOptions yellow;
    yellow.source = StamenSource::kYellowness;
    return yellow;
  }();
  EllipsePoints ellipse_points = EllipsePoints::kContour;  // points the AMS ellipse is fitted to
  OrientationOptions orientation;    // paper C's arrow A -> B, or fused with the ellipse axis
  // Point B for the orientation: the petal-tip centre (FindPetalTips) when this many petals
  // are found (cantaloupe: 5), else the ellipse centre (paper C). 0 = always the ellipse.
  int petal_tips = 5;
  // Cantaloupe, when the petal tips were found: the pistil is searched only within
  // (pistil_reach + pistil_reach_tilt x sin(tilt)) x the ellipse's semi-major axis around
  // their centre B (PistilPrior: the arrow A -> B is the ring offset x sin(tilt), the ring
  // offset at most ~0.4 petal radii), then in the whole flower if nothing is found there.
  // Both 0 = the whole flower (paper C). Chosen on dev seeds 1-30, 2001-2030 (0.35 flat, 0.25 +
  // 0.35, 0.2 + 0.3: the last has the fewest pistils > 3 px off).
  double pistil_reach = 0.2;
  double pistil_reach_tilt = 0.3;
  SplitOptions split;                // touching flowers
  // Growth orientation from the silhouette's second moments (GrowthAxis), fused with the
  // arrow A -> centre; false = the arrow alone (paper C's method with the centre above).
  bool growth_axis = true;
  GrowthAxisOptions growth;
  // The lens model of the images: the moments are then taken in the undistorted view facing
  // the pistil and FlowerDetection::growth.axis_in_camera is set. Without it, in the image.
  std::optional<calibration::CameraModel> camera;

  Status Validate() const;
};

struct FlowerDetection {
  int id = 0;                      // 1..N, by decreasing area
  cv::Rect bbox;                   // px, image coordinates
  int area_px = 0;                 // flower pixels
  cv::Point2d pistil;              // A (u, v), px; the stamen centroid for chrysanthemums
  bool pistil_found = false;       // false: no pistil seen; A = B, orientation NaN
  EllipseFit ellipse;              // AMS ellipse of the petal contour (paper C's B = its centre)
  cv::Point2d centre;              // B used for the orientation: the petal-tip centre when the
                                   // tips were found, else the ellipse centre
  bool centre_from_tips = false;   // which of the two `centre` is
  // Growth orientation: image angle at A of the growth direction, [0, 360); NaN when no
  // pistil was found. With growth_axis (the default) it is `growth.orientation_deg`, else the
  // image angle of A -> centre.
  double orientation_deg = 0.0;
  double orientation_sigma_deg = 0.0;  // its expected error, degrees
  // Paper C's method, kept beside it: the image angle of A -> ellipse centre, and the tilt
  // acos(b / a) of the AMS ellipse, [0, 90].
  double paper_orientation_deg = 0.0;
  double tilt_deg = 0.0;
  GrowthAxis growth;               // the silhouette-moment estimate (valid = false when not run)
  // Confidence in [0, 1]: IoU of the fitted ellipse with the flower region (is it a flower-
  // shaped blob?) times the key-point confidence (circularity of the pistil contour, 1 for a
  // stamen disc found by colour, 0.5 when no pistil was found).
  double score = 0.0;
  std::vector<cv::Point> contour;  // outer petal contour, image coordinates
  std::optional<cv::Point2d> stamen_centroid;  // chrysanthemum: centroid of its largest stamen region
  int stamen_area_px = 0;          // chrysanthemum: that region's area
  cv::Rect stamen_bbox;            // chrysanthemum: that region's bounding box, px (empty: none)
};

struct DetectionResult {
  Species species = Species::kCantaloupe;
  SegmentationMethod method = SegmentationMethod::kBest;
  std::vector<FlowerDetection> flowers;  // by decreasing area
  cv::Mat mask;                          // CV_8UC1 flower mask (255 = flower)
  cv::Mat stamen_mask;                   // chrysanthemum: CV_8UC1 stamen pixels, else empty
  StageTimings timings;                  // per stage, ms: segment.*, regions, stamens, keypoints
  double total_ms = 0.0;                 // wall-clock time of the whole call
};

// image_bgr: CV_8UC3 BGR frame (any size >= 16x16). Bad input or options give an Error.
Expected<DetectionResult> DetectFlowers(const cv::Mat& image_bgr, const DetectorOptions& options);

}  // namespace anthesis::vision
