#include "vision/stamen.h"

#include <algorithm>
#include <array>
#include <vector>
#include <string>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/grey_transform.h"
#include "vision/image_checks.h"
#include "vision/internal/components.h"
#include "vision/thresholds.h"

namespace anthesis::vision {

Status StamenOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(fcm.Validate());
  if (min_yellowness < 0 || min_yellowness > 254 || open_radius_px < 0 || open_radius_px > 20 ||
      min_area_px < 1 || outside_reach_px < 0 || outside_reach_px > 20) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "stamen options out of range (min_yellowness 0..254, open radius and outside reach 0..20 px, "
                     "min area >= 1 px)");
  }
  return Status::Ok();
}

Expected<StamenResult> FindStamens(const cv::Mat& image_bgr, const cv::Mat& within,
                                   const StamenOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image_bgr, CV_8UC3, "colour image"));
  if (!within.empty()) {
    ANTHESIS_RETURN_IF_ERROR(CheckImage(within, CV_8UC1, "flower mask"));
    ANTHESIS_RETURN_IF_ERROR(CheckSameSize(image_bgr, within, "image and flower mask"));
  }
  try {
    StamenResult result;
    Stopwatch watch;
    if (options.source == StamenSource::kFcm) {
      auto saturation = ComputeGrey(image_bgr, GreyTransform::kSaturation);
      if (!saturation.ok()) return saturation.error();
      result.timings.push_back({"saturation", watch.ElapsedMs()});
      watch.Restart();
      // Cluster the flower's own pixels when a flower mask is given: then the three classes are
      // petals, shaded petal edges and stamens, and saturated leaves cannot take the top class.
      auto histogram = ComputeHistogram(*saturation, within);
      if (!histogram.ok()) return histogram.error();
      auto fcm = HistogramFcm(*histogram, options.fcm);
      if (!fcm.ok()) return fcm.error();
      result.fcm_centres = fcm->centres;
      result.fcm_iterations = fcm->iterations;
      std::array<uint8_t, 256> top{};
      for (int k = 0; k < 256; ++k) top[k] = fcm->level_class[k] == options.fcm.clusters - 1 ? 255 : 0;
      auto mask = LabelLevels(*saturation, top);
      if (!mask.ok()) return mask.error();
      result.mask = *mask;
    } else {
      auto yellow = ComputeGrey(image_bgr, GreyTransform::kYellowness);
      if (!yellow.ok()) return yellow.error();
      result.timings.push_back({"saturation", watch.ElapsedMs()});
      watch.Restart();
      result.mask = *yellow > options.min_yellowness;  // the yellow pixels: the outside reach's too
    }
    if (!within.empty()) {
      if (options.outside_reach_px > 0) {
        // Near the mask, outside it, only yellow pixels (leaves and soil are not).
        const int r = options.outside_reach_px;
        cv::Mat allowed;
        cv::dilate(within, allowed, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
        // (A fresh header: assigning a comparison to one that shares the mask's data would
        // write into the mask.)
        cv::Mat yellow_pixels;
        if (options.source == StamenSource::kFcm) {
          auto yellow = ComputeGrey(image_bgr, GreyTransform::kYellowness);
          if (!yellow.ok()) return yellow.error();
          yellow_pixels = *yellow > options.min_yellowness;
        } else {
          yellow_pixels = result.mask;  // already the yellow pixels
        }
        allowed &= yellow_pixels | within;
        result.mask &= allowed;
      } else {
        result.mask &= within;
      }
    }
    if (options.open_radius_px > 0) {
      const int r = options.open_radius_px;
      cv::morphologyEx(result.mask, result.mask, cv::MORPH_OPEN,
                       cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    }
    result.timings.push_back({"cluster", watch.ElapsedMs()});
    watch.Restart();
    cv::Mat labels;
    const auto stats = internal::LabelComponents(result.mask, 8, labels);
    std::vector<uint8_t> drop(stats.size(), 0);
    bool any_dropped = false;
    for (size_t i = 1; i < stats.size(); ++i) {
      const int area = stats[i].area;
      if (area < options.min_area_px) {
        drop[i] = 1;
        any_dropped = true;
        continue;
      }
      StamenRegion region;
      region.area_px = area;
      region.centroid = stats[i].centroid();
      region.bbox = stats[i].bbox();
      result.regions.push_back(region);
    }
    if (any_dropped) {
      for (int y = 0; y < labels.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        uint8_t* m = result.mask.ptr<uint8_t>(y);
        for (int x = 0; x < labels.cols; ++x) {
          if (drop[l[x]] != 0) m[x] = 0;
        }
      }
    }
    std::sort(result.regions.begin(), result.regions.end(),
              [](const StamenRegion& a, const StamenRegion& b) { return a.area_px > b.area_px; });
    result.timings.push_back({"regions", watch.ElapsedMs()});
    return result;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("stamen search failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
