#include "vision/segmentation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/image_checks.h"
#include "vision/internal/components.h"

namespace anthesis::vision {

namespace {

constexpr std::array<std::pair<SegmentationMethod, const char*>, 5> kMethodNames = {{
    {SegmentationMethod::kBest, "best"},
    {SegmentationMethod::kTwoLevel, "twolevel"},
    {SegmentationMethod::kOtsu, "otsu"},
    {SegmentationMethod::kFcm, "fcm"},
    {SegmentationMethod::kFcmPixel, "fcm-pixel"},
}};

constexpr int kMinImageSide = 16;

// Adds a timing entry for the stage that ran since `watch` was last restarted.
void Lap(StageTimings& timings, const char* stage, Stopwatch& watch) {
  timings.push_back({stage, watch.ElapsedMs()});
  watch.Restart();
}

Expected<cv::Mat> ThresholdImage(const cv::Mat& grey, double threshold) {
  return ThresholdAbove(grey, threshold);
}

Status SegmentByThreshold(const cv::Mat& image_bgr, Species species,
                          const SegmentationOptions& options, SegmentationResult& result,
                          cv::Mat& raw) {
  const bool two_level = options.method == SegmentationMethod::kTwoLevel;
  result.grey = options.grey.value_or(two_level ? DefaultTwoLevelGrey(species) : GreyTransform::kLuma);
  Stopwatch watch;
  auto grey = ComputeGrey(image_bgr, result.grey);
  if (!grey.ok()) return grey.error();
  Lap(result.timings, "grey", watch);
  auto histogram = ComputeHistogram(*grey);
  if (!histogram.ok()) return histogram.error();
  if (two_level) {
    // The dead zone on the histogram (levels <= D -> 0, the rest shifted down by D) equals it
    // on the image, without another pass over the pixels.
    const int dead_zone = result.grey == GreyTransform::kYellowness ? options.yellowness_dead_zone : 0;
    Histogram256 shifted{};
    for (int i = 0; i < 256; ++i) shifted[std::max(0, i - dead_zone)] += (*histogram)[i];
    auto thresholds = ComputeTwoLevelThresholds(shifted);
    if (!thresholds.ok()) return thresholds.error();
    result.two_level = *thresholds;
    result.dead_zone = dead_zone;
    result.threshold = thresholds->global + dead_zone;
  } else {
    auto otsu = OtsuThreshold(*histogram);
    if (!otsu.ok()) return otsu.error();
    result.threshold = *otsu;
  }
  auto mask = ThresholdImage(*grey, result.threshold);
  if (!mask.ok()) return mask.error();
  raw = *mask;
  Lap(result.timings, "threshold", watch);
  return Status::Ok();
}

Status SegmentByFcm(const cv::Mat& image_bgr, Species species, const SegmentationOptions& options,
                    SegmentationResult& result, cv::Mat& raw) {
  result.grey = GreyTransform::kSaturation;
  result.threshold = std::numeric_limits<double>::quiet_NaN();
  Stopwatch watch;
  auto saturation = ComputeGrey(image_bgr, GreyTransform::kSaturation);
  if (!saturation.ok()) return saturation.error();
  Lap(result.timings, "grey", watch);
  if (options.method == SegmentationMethod::kFcm) {
    auto histogram = ComputeHistogram(*saturation);
    if (!histogram.ok()) return histogram.error();
    auto fcm = HistogramFcm(*histogram, options.fcm);
    if (!fcm.ok()) return fcm.error();
    auto classes = LabelLevels(*saturation, fcm->level_class);
    if (!classes.ok()) return classes.error();
    result.fcm_centres = fcm->centres;
    result.fcm_iterations = fcm->iterations;
    result.fcm_converged = fcm->converged;
    result.fcm_classes = *classes;
  } else {
    auto fcm = PixelFcm(*saturation, options.fcm);
    if (!fcm.ok()) return fcm.error();
    result.fcm_centres = fcm->centres;
    result.fcm_iterations = fcm->iterations;
    result.fcm_converged = fcm->converged;
    result.fcm_classes = fcm->labels;
  }
  Lap(result.timings, "cluster", watch);
  const int top = options.fcm.clusters - 1;
  cv::Mat high = result.fcm_classes == top;  // stamens (chrysanthemum), yellow petals (cantaloupe)
  if (species == Species::kCantaloupe) {
    raw = high;
  } else {
    // Paper H: white petals are the low-saturation class, stamens the high one. Grey soil and
    // sky are low-saturation too, so a flower is a stamen region plus the low-saturation pixels
    // around it, out to the reach of the petals (paper H's disc is about a third of the head).
    cv::Mat low = result.fcm_classes == 0;
    cv::Mat petal_reach = cv::Mat::zeros(low.size(), CV_8UC1);
    cv::Mat labels;
    const auto stamens = internal::LabelComponents(high, 8, labels);
    for (size_t i = 1; i < stamens.size(); ++i) {
      if (stamens[i].area < options.fcm_min_stamen_px) continue;
      const double radius = options.fcm_petal_reach * std::sqrt(stamens[i].area / 3.14159265358979323846);
      cv::circle(petal_reach, stamens[i].centroid(), static_cast<int>(std::lround(radius)), cv::Scalar(255), cv::FILLED);
    }
    cv::Mat candidates = (low & petal_reach) | (high & petal_reach);
    raw = KeepComponentsContaining(candidates, high & petal_reach);
  }
  Lap(result.timings, "threshold", watch);
  return Status::Ok();
}

Status SegmentBest(const cv::Mat& image_bgr, Species species, const SegmentationOptions& options,
                   SegmentationResult& result, cv::Mat& raw) {
  const BestSegmentationOptions& best = options.best;
  Stopwatch watch;
  if (species == Species::kCantaloupe) {
    result.grey = GreyTransform::kYellowness;
    auto yellow = ComputeGrey(image_bgr, GreyTransform::kYellowness);
    if (!yellow.ok()) return yellow.error();
    Lap(result.timings, "grey", watch);
    auto histogram = ComputeHistogram(*yellow);
    if (!histogram.ok()) return histogram.error();
    // The lower of paper C's two-level threshold and Otsu's: each alone misses pale or shaded
    // petals on some images (two-level when flowers fill much of the view, Otsu when they are
    // few), and both stay above the leaves.
    auto otsu = OtsuThreshold(*histogram);
    if (!otsu.ok()) return otsu.error();
    auto two_level = ComputeTwoLevelThresholds(*histogram);
    if (!two_level.ok()) return two_level.error();
    result.two_level = *two_level;
    result.threshold = std::max<double>(std::min<double>(*otsu, two_level->global), best.min_yellowness);
    auto mask = ThresholdImage(*yellow, result.threshold);
    if (!mask.ok()) return mask.error();
    raw = *mask;
  } else {
    result.grey = GreyTransform::kWhiteness;
    auto white = ComputeGrey(image_bgr, GreyTransform::kWhiteness);
    if (!white.ok()) return white.error();
    auto yellow = ComputeGrey(image_bgr, GreyTransform::kYellowness);
    if (!yellow.ok()) return yellow.error();
    Lap(result.timings, "grey", watch);
    auto histogram = ComputeHistogram(*white);
    if (!histogram.ok()) return histogram.error();
    auto otsu = OtsuThreshold(*histogram);
    if (!otsu.ok()) return otsu.error();
    result.threshold = std::max(*otsu, best.min_whiteness);
    auto petals = ThresholdImage(*white, result.threshold);
    if (!petals.ok()) return petals.error();
    cv::Mat centre = *yellow > best.centre_min_yellowness;
    raw = AddTouchingComponents(*petals, centre);
  }
  Lap(result.timings, "threshold", watch);
  return Status::Ok();
}

}  // namespace

const char* SegmentationMethodName(SegmentationMethod method) {
  for (const auto& [m, name] : kMethodNames) {
    if (m == method) return name;
  }
  return "unknown";
}

Expected<SegmentationMethod> ParseSegmentationMethod(const std::string& name) {
  for (const auto& [m, n] : kMethodNames) {
    if (name == n) return m;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown segmentation method '" + name +
                       "' (use best, twolevel, otsu, fcm or fcm-pixel)");
}

GreyTransform DefaultTwoLevelGrey(Species species) {
  return species == Species::kCantaloupe ? GreyTransform::kYellowness : GreyTransform::kWhiteness;
}

Status BestSegmentationOptions::Validate() const {
  if (min_yellowness < 0 || min_yellowness > 254 || min_whiteness < 0 || min_whiteness > 254 ||
      centre_min_yellowness < 0 || centre_min_yellowness > 254) {
    return MakeError(ErrorCode::kInvalidArgument, "best segmentation levels must be in [0, 254]");
  }
  if (!(hole_close_fraction >= 0.0 && hole_close_fraction <= 0.25)) {
    return MakeError(ErrorCode::kInvalidArgument, "hole_close_fraction must be in [0, 0.25]");
  }
  return Status::Ok();
}

Status SegmentationOptions::Validate() const {
  if (!(std::isfinite(fcm_petal_reach) && fcm_petal_reach >= 1.0 && fcm_petal_reach <= 20.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "fcm_petal_reach must be in [1, 20]");
  }
  if (fcm_min_stamen_px < 1) return MakeError(ErrorCode::kInvalidArgument, "fcm_min_stamen_px must be >= 1");
  if (yellowness_dead_zone < 0 || yellowness_dead_zone > 200) {
    return MakeError(ErrorCode::kInvalidArgument, "yellowness_dead_zone must be in [0, 200]");
  }
  ANTHESIS_RETURN_IF_ERROR(cleanup.Validate());
  ANTHESIS_RETURN_IF_ERROR(fcm.Validate());
  ANTHESIS_RETURN_IF_ERROR(best.Validate());
  return Status::Ok();
}

Status CheckFlowerImage(const cv::Mat& image_bgr) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image_bgr, CV_8UC3, "colour image"));
  if (image_bgr.cols < kMinImageSide || image_bgr.rows < kMinImageSide) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "image is " + std::to_string(image_bgr.cols) + "x" +
                         std::to_string(image_bgr.rows) + " pixels, smaller than the " +
                         std::to_string(kMinImageSide) + "x" + std::to_string(kMinImageSide) +
                         " minimum");
  }
  // Uniform images (all black, all white, a lens cap) have nothing to segment. A real photo
  // differs from its first pixel within a few pixels, so this scan ends almost at once.
  const cv::Vec3b first = image_bgr.at<cv::Vec3b>(0, 0);
  for (int y = 0; y < image_bgr.rows; ++y) {
    const cv::Vec3b* row = image_bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < image_bgr.cols; ++x) {
      if (row[x] != first) return Status::Ok();
    }
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "image is uniform (every pixel is BGR " + std::to_string(first[0]) + "," +
                       std::to_string(first[1]) + "," + std::to_string(first[2]) +
                       "): nothing to segment");
}

Expected<SegmentationResult> SegmentFlowers(const cv::Mat& image_bgr, Species species,
                                            const SegmentationOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckFlowerImage(image_bgr));
  try {
    SegmentationResult result;
    result.method = options.method;
    cv::Mat raw;
    switch (options.method) {
      case SegmentationMethod::kTwoLevel:
      case SegmentationMethod::kOtsu:
        ANTHESIS_RETURN_IF_ERROR(SegmentByThreshold(image_bgr, species, options, result, raw));
        break;
      case SegmentationMethod::kFcm:
      case SegmentationMethod::kFcmPixel:
        ANTHESIS_RETURN_IF_ERROR(SegmentByFcm(image_bgr, species, options, result, raw));
        break;
      case SegmentationMethod::kBest:
        ANTHESIS_RETURN_IF_ERROR(SegmentBest(image_bgr, species, options, result, raw));
        break;
    }
    Stopwatch watch;
    auto mask = CleanMask(raw, options.cleanup);
    if (!mask.ok()) return mask.error();
    result.mask = *mask;
    if (options.method == SegmentationMethod::kBest) {
      const int radius = static_cast<int>(std::lround(options.best.hole_close_fraction *
                                                      std::max(image_bgr.cols, image_bgr.rows)));
      FillNearlyEnclosedHoles(result.mask, radius);
    }
    Lap(result.timings, "cleanup", watch);
    return result;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("segmentation failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
