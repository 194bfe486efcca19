// The input checks both pistil searches run first (FindPistilCandidates and FindStigmaSphere),
// kept in one place so their error messages and limits cannot drift apart.
#pragma once

#include <cmath>
#include <optional>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/image_checks.h"
#include "vision/keypoints.h"

namespace anthesis::vision::internal {

// A colour image, an 8-bit flower mask the size of `roi`, `roi` inside the image, and a prior
// (when given) with a finite centre and a positive reach.
inline Status CheckPistilSearchInputs(const cv::Mat& image_bgr, const cv::Mat& region_mask, const cv::Rect& roi,
                                      const std::optional<PistilPrior>& prior) {
  if (prior && !(std::isfinite(prior->centre.x) && std::isfinite(prior->centre.y) && prior->radius_px > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "pistil prior needs a finite centre and a positive reach");
  }
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image_bgr, CV_8UC3, "colour image"));
  ANTHESIS_RETURN_IF_ERROR(CheckImage(region_mask, CV_8UC1, "flower mask"));
  if ((roi & cv::Rect(0, 0, image_bgr.cols, image_bgr.rows)) != roi || roi.size() != region_mask.size()) {
    return MakeError(ErrorCode::kInvalidArgument, "flower ROI is outside the image or does not match its mask");
  }
  return Status::Ok();
}

}  // namespace anthesis::vision::internal
