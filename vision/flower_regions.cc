#include "vision/flower_regions.h"

#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"
#include "vision/internal/components.h"

namespace anthesis::vision {

Status RegionOptions::Validate() const {
  if (min_area_px < 1) return MakeError(ErrorCode::kInvalidArgument, "min_area_px must be >= 1");
  if (!(max_area_fraction > 0.0 && max_area_fraction <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "max_area_fraction must be in (0, 1]");
  }
  return Status::Ok();
}

cv::Mat RegionMask(const RegionSet& set, int label, const cv::Rect& roi) {
  cv::Mat out;
  cv::compare(set.labels(roi), cv::Scalar(label), out, cv::CMP_EQ);
  return out;
}

Expected<RegionSet> ExtractFlowerRegions(const cv::Mat& mask, const RegionOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(mask, CV_8UC1, "mask"));
  try {
    RegionSet set;
    const auto stats = internal::LabelComponents(mask, 8, set.labels);
    const double max_area = options.max_area_fraction * static_cast<double>(mask.total());
    for (size_t i = 1; i < stats.size(); ++i) {
      FlowerRegion region;
      region.label = static_cast<int>(i);
      region.bbox = stats[i].bbox();
      region.area_px = stats[i].area;
      region.centroid = stats[i].centroid();
      region.touches_border = region.bbox.x == 0 || region.bbox.y == 0 ||
                              region.bbox.br().x == mask.cols || region.bbox.br().y == mask.rows;
      if (region.area_px < options.min_area_px || region.area_px > max_area) continue;
      if (options.drop_border_touching && region.touches_border) continue;
      // Outer contour from a padded crop, so regions on the border still close their contour.
      cv::Mat crop;
      cv::copyMakeBorder(RegionMask(set, region.label, region.bbox), crop, 1, 1, 1, 1, cv::BORDER_CONSTANT,
                         cv::Scalar(0));
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(crop, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      size_t longest = 0;
      for (size_t c = 1; c < contours.size(); ++c) {
        if (contours[c].size() > contours[longest].size()) longest = c;
      }
      if (contours.empty()) continue;
      region.contour = std::move(contours[longest]);
      for (auto& p : region.contour) p += region.bbox.tl() - cv::Point(1, 1);
      set.regions.push_back(std::move(region));
    }
    return set;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("region extraction failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
