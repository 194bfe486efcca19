// Flower segmentation: a binary flower mask from a colour image, by paper C's two-level global
// threshold, Otsu's threshold (the paper's baseline), paper H's S-channel fuzzy C-means (fast
// or pixel-wise), or the project's `best` colour-aware method per species.
//
// Every method: colour image -> grey/feature image -> raw mask -> clean-up (opening, closing,
// hole filling, small-component removal). `best` additionally fills the holes a larger closing
// encloses (a pistil or stamen disc at the edge of an open petal ring).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/fcm.h"
#include "vision/grey_transform.h"
#include "vision/mask_cleanup.h"
#include "vision/species.h"
#include "vision/stage_timings.h"
#include "vision/thresholds.h"

namespace anthesis::vision {

enum class SegmentationMethod {
  kBest,      // colour-aware, per species (see BestSegmentationOptions)
  kTwoLevel,  // paper C: global threshold T of the two-level method on the species' grey image
  kOtsu,      // Otsu's threshold on luma (the paper's baseline)
  kFcm,       // paper H: fast (histogram-weighted) FCM on HSV saturation
  kFcmPixel,  // pixel-wise FCM on HSV saturation (same labels as kFcm, much slower)
};

const char* SegmentationMethodName(SegmentationMethod method);
Expected<SegmentationMethod> ParseSegmentationMethod(const std::string& name);

// The grey image paper C's two-level method runs on by default, chosen by measurement
// (docs/vision-2d.md): yellowness for cantaloupe (yellow petals against green leaves),
// whiteness for chrysanthemum (white petals).
GreyTransform DefaultTwoLevelGrey(Species species);

struct BestSegmentationOptions {
  // Cantaloupe: the lower of Otsu's and paper C's two-level threshold on yellowness (per
  // image), never below this level, so an image without yellow flowers does not split its
  // leaves in two.
  int min_yellowness = 35;
  // Chrysanthemum: Otsu's threshold on whiteness min(R,G,B), never below this level.
  int min_whiteness = 50;
  // Chrysanthemum: yellow regions (yellowness above this) that touch white petals join the
  // flower as its stamen disc.
  int centre_min_yellowness = 60;
  // Holes enclosed after a closing with a disc of this radius (a share of the longer image
  // side) are filled: a dark disc inside a ring of petals that is not quite closed.
  double hole_close_fraction = 0.03;

  Status Validate() const;
};

struct SegmentationOptions {
  SegmentationMethod method = SegmentationMethod::kBest;
  // twolevel / otsu: grey image to threshold; unset = DefaultTwoLevelGrey(species) for
  // twolevel and luma for otsu.
  std::optional<GreyTransform> grey;
  // twolevel on the yellowness image: levels up to this are leaf and soil noise (the colour of
  // a dim green pixel scatters over the first few tens of levels) and count as level 0 for the
  // paper's rule, the levels above shift down by as much. The rule itself is unchanged; only
  // the grey image it sees is ours. Without it, a dim scene whose flowers cover under 2 % of
  // the frame gets T = mu2 inside the leaves' noise. 0 = off.
  int yellowness_dead_zone = 20;
  MaskCleanupOptions cleanup;     // applied to every method's raw mask
  FcmOptions fcm;                 // fcm / fcm-pixel (paper H: c = 3, m = 1.8, eps = 0.001)
  // fcm / fcm-pixel, chrysanthemum: petals are the lowest class within this many stamen-disc
  // radii of a stamen region of at least fcm_min_stamen_px pixels.
  double fcm_petal_reach = 5.0;
  int fcm_min_stamen_px = 12;
  BestSegmentationOptions best;   // best

  Status Validate() const;
};

struct SegmentationResult {
  cv::Mat mask;  // CV_8UC1, 255 = flower, 0 = rest; same size as the input
  SegmentationMethod method = SegmentationMethod::kBest;
  GreyTransform grey = GreyTransform::kLuma;  // the image that was thresholded or clustered
  double threshold = 0.0;  // grey level used (pixels above it are flower); NaN for fcm
  // twolevel: the dead zone applied (SegmentationOptions::yellowness_dead_zone, 0 = none);
  // two_level's levels are those of the shifted image, threshold = its T + dead_zone.
  int dead_zone = 0;
  std::optional<TwoLevelThresholds> two_level;  // twolevel: lambda_a, lambda_g, mu1, mu2, T
  // fcm / fcm-pixel: ascending centres (saturation levels), iterations, and the class image
  // (CV_8UC1, 0 = lowest saturation .. clusters-1 = highest = stamens).
  std::vector<double> fcm_centres;
  int fcm_iterations = 0;
  bool fcm_converged = false;
  cv::Mat fcm_classes;
  StageTimings timings;  // "grey", "threshold" or "cluster", "cleanup" (ms)
};

// image_bgr: CV_8UC3 BGR, at least 16x16 pixels, not uniform.
Expected<SegmentationResult> SegmentFlowers(const cv::Mat& image_bgr, Species species,
                                            const SegmentationOptions& options);

// Checks shared by every vision entry point that takes a photo: type, minimum size, and not a
// uniform (all-black, all-white, single colour) image.
Status CheckFlowerImage(const cv::Mat& image_bgr);

}  // namespace anthesis::vision
