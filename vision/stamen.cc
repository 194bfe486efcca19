#include "vision/stamen.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <vector>
#include <string>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/grey_transform.h"
#include "vision/image_checks.h"
#include "vision/internal/byte_words.h"
#include "vision/internal/components.h"
#include "vision/thresholds.h"

namespace anthesis::vision {

namespace {

using internal::NonZeroBytesAt;

// `yellow` & (`within` dilated by `kernel`, anchor at its centre, OpenCV's neutral border), in
// place: the same pixels as cv::dilate then the masks' AND, but the dilation looked up only at
// the yellow pixels outside `within` (few: most yellow pixels lie in a flower). Each kernel
// row is an interval of columns (an ellipse's); per image row, a running count of `within`
// pixels answers "any within pixel in this interval" in O(1). Returns false (nothing done)
// when a kernel row is not one interval.
bool KeepYellowNearWithin(cv::Mat& yellow, const cv::Mat& within, const cv::Mat& kernel) {
  const int rows = yellow.rows;
  const int cols = yellow.cols;
  const int ax = kernel.cols / 2;
  const int ay = kernel.rows / 2;
  std::vector<int> first(kernel.rows, -1);  // each kernel row's column interval
  std::vector<int> last(kernel.rows, -2);
  for (int ky = 0; ky < kernel.rows; ++ky) {
    const uint8_t* k = kernel.ptr<uint8_t>(ky);
    for (int kx = 0; kx < kernel.cols; ++kx) {
      if (k[kx] == 0) continue;
      if (first[ky] < 0) {
        first[ky] = kx;
      } else if (last[ky] != kx - 1) {
        return false;
      }
      last[ky] = kx;
    }
  }
  // counts[y][x]: within pixels of row y left of column x (rows made when first needed).
  std::vector<std::vector<int>> counts(static_cast<size_t>(rows));
  auto row_counts = [&](int y) -> const std::vector<int>& {
    std::vector<int>& c = counts[static_cast<size_t>(y)];
    if (c.empty()) {
      c.resize(static_cast<size_t>(cols) + 1);
      const uint8_t* w = within.ptr<uint8_t>(y);
      c[0] = 0;
      for (int x = 0; x < cols; ++x) c[x + 1] = c[x] + (w[x] != 0 ? 1 : 0);
    }
    return c;
  };
  for (int y = 0; y < rows; ++y) {
    uint8_t* m = yellow.ptr<uint8_t>(y);
    const uint8_t* w = within.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      // Runs without a yellow pixel outside the mask (most of an image) skipped 8 at a time.
      while (x + 8 <= cols) {
        if ((NonZeroBytesAt(m + x) & ~NonZeroBytesAt(w + x)) != 0) break;
        x += 8;
      }
      if (x >= cols) break;
      if (m[x] == 0 || w[x] != 0) continue;
      bool near = false;
      for (int ky = 0; ky < kernel.rows && !near; ++ky) {
        if (first[ky] < 0) continue;
        const int yy = y + ky - ay;
        if (yy < 0 || yy >= rows) continue;
        const int x0 = std::max(0, x + first[ky] - ax);
        const int x1 = std::min(cols - 1, x + last[ky] - ax);
        if (x0 > x1) continue;
        const std::vector<int>& c = row_counts(yy);
        near = c[x1 + 1] - c[x0] > 0;
      }
      if (!near) m[x] = 0;
    }
  }
  return true;
}

}  // namespace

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
        const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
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
        // mask & dilated(within) & (yellow | within); for the yellowness source the mask is the
        // yellow pixels, so that is the yellow pixels within reach of the flower mask.
        const bool sparse = options.source != StamenSource::kFcm && KeepYellowNearWithin(result.mask, within, kernel);
        if (!sparse) {
          cv::Mat allowed;
          cv::dilate(within, allowed, kernel);
          allowed &= yellow_pixels | within;
          result.mask &= allowed;
        }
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
