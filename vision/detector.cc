#include "vision/detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"

namespace anthesis::vision {

namespace {

constexpr double kNoPistilConfidence = 0.5;

// The largest stamen region whose centroid falls inside the flower region.
const StamenRegion* StamenOfRegion(const StamenResult& stamens, const RegionSet& set, int label) {
  for (const auto& s : stamens.regions) {  // largest first
    const cv::Point p(static_cast<int>(std::lround(s.centroid.x)), static_cast<int>(std::lround(s.centroid.y)));
    if (p.x < 0 || p.y < 0 || p.x >= set.labels.cols || p.y >= set.labels.rows) continue;
    if (set.labels.at<int>(p) == label) return &s;
  }
  return nullptr;
}

}  // namespace

Status DetectorOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(segmentation.Validate());
  ANTHESIS_RETURN_IF_ERROR(regions.Validate());
  ANTHESIS_RETURN_IF_ERROR(pistil.Validate());
  ANTHESIS_RETURN_IF_ERROR(stamen.Validate());
  return Status::Ok();
}

Expected<DetectionResult> DetectFlowers(const cv::Mat& image_bgr, const DetectorOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  Stopwatch total;
  DetectionResult result;
  result.species = options.species;
  result.method = options.segmentation.method;
  auto segmentation = SegmentFlowers(image_bgr, options.species, options.segmentation);
  if (!segmentation.ok()) return segmentation.error();
  for (const auto& t : segmentation->timings) result.timings.push_back({"segment." + t.stage, t.ms});
  result.mask = segmentation->mask;

  try {
    Stopwatch watch;
    auto regions = ExtractFlowerRegions(result.mask, options.regions);
    if (!regions.ok()) return regions.error();
    result.timings.push_back({"regions", watch.ElapsedMs()});

    std::optional<StamenResult> stamens;
    if (options.species == Species::kChrysanthemum) {
      watch.Restart();
      auto found = FindStamens(image_bgr, result.mask, options.stamen);
      if (!found.ok()) return found.error();
      stamens = std::move(*found);
      result.stamen_mask = stamens->mask;
      result.timings.push_back({"stamens", watch.ElapsedMs()});
    }

    watch.Restart();
    for (auto& region : regions->regions) {
      auto ellipse = FitPetalEllipse(region.contour, options.ellipse_points);
      if (!ellipse.ok()) continue;  // a degenerate sliver, not a flower
      FlowerDetection flower;
      flower.bbox = region.bbox;
      flower.area_px = region.area_px;
      flower.ellipse = *ellipse;
      flower.tilt_deg = TiltDeg(flower.ellipse);
      const cv::Mat region_mask = RegionMask(*regions, region.label, region.bbox);
      double keypoint_confidence = kNoPistilConfidence;
      const StamenRegion* stamen = stamens ? StamenOfRegion(*stamens, *regions, region.label) : nullptr;
      if (stamen != nullptr) {
        flower.stamen_centroid = stamen->centroid;
        flower.stamen_area_px = stamen->area_px;
        flower.pistil = stamen->centroid;
        flower.pistil_found = true;
        keypoint_confidence = 1.0;
      } else {
        auto pistil = FindPistil(image_bgr, region_mask, region.bbox, options.pistil);
        if (!pistil.ok()) return pistil.error();
        if (pistil->found) {
          flower.pistil = pistil->point;
          flower.pistil_found = true;
          keypoint_confidence = pistil->circularity;
        }
      }
      if (flower.pistil_found) {
        flower.orientation_deg = OrientationDeg(flower.pistil, flower.ellipse.centre);
      } else {
        flower.pistil = flower.ellipse.centre;
        flower.orientation_deg = std::numeric_limits<double>::quiet_NaN();
      }
      if (!std::isfinite(flower.orientation_deg)) flower.orientation_deg = std::numeric_limits<double>::quiet_NaN();
      flower.score = EllipseRegionIoU(flower.ellipse, region_mask, region.bbox) * keypoint_confidence;
      flower.contour = std::move(region.contour);
      result.flowers.push_back(std::move(flower));
    }
    std::stable_sort(result.flowers.begin(), result.flowers.end(),
                     [](const FlowerDetection& a, const FlowerDetection& b) { return a.area_px > b.area_px; });
    for (size_t i = 0; i < result.flowers.size(); ++i) result.flowers[i].id = static_cast<int>(i + 1);
    result.timings.push_back({"keypoints", watch.ElapsedMs()});
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("detection failed: ") + e.what());
  }
  result.total_ms = total.ElapsedMs();
  return result;
}

}  // namespace anthesis::vision
