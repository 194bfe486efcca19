#include "vision/region_depth.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

double MedianOf(std::vector<double>& v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + static_cast<long>(mid));
  return 0.5 * (lower + upper);
}

}  // namespace

Status RegionDepthOptions::Validate() const {
  if (!(outlier_mad_factor > 0.0) || !(min_outlier_band_px >= 0.0) || !(disparity_floor_px >= 0.0) ||
      !(correlated_pixels >= 1.0) || min_valid_pixels < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "region depth options out of range");
  }
  return Status::Ok();
}

Expected<RegionDisparity> RobustRegionDisparity(const cv::Mat& disparity, const cv::Mat& mask,
                                                const RegionDepthOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(disparity, CV_32FC1, "disparity map"));
  ANTHESIS_RETURN_IF_ERROR(CheckImage(mask, CV_8UC1, "region mask"));
  ANTHESIS_RETURN_IF_ERROR(CheckSameSize(disparity, mask, "disparity map and region mask"));
  RegionDisparity r;
  std::vector<double> values;
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] == 0) continue;
      ++r.region_pixels;
      if (std::isfinite(d[x])) values.push_back(d[x]);
    }
  }
  r.valid_pixels = static_cast<int>(values.size());
  if (r.region_pixels == 0) return MakeError(ErrorCode::kInvalidArgument, "region is empty");
  if (r.valid_pixels < options.min_valid_pixels) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "only " + std::to_string(r.valid_pixels) + " of " + std::to_string(r.region_pixels) +
                         " region pixels have a valid disparity (need " + std::to_string(options.min_valid_pixels) +
                         ")");
  }
  std::vector<double> work = values;
  const double median = MedianOf(work);
  for (double& v : work) v = std::abs(v - median);
  const double mad = MedianOf(work);
  const double band = std::max(options.min_outlier_band_px, options.outlier_mad_factor * 1.4826 * mad);
  std::vector<double> inliers;
  for (double v : values) {
    if (std::abs(v - median) <= band) inliers.push_back(v);
  }
  r.inliers = static_cast<int>(inliers.size());
  work = inliers;
  r.disparity_px = MedianOf(work);
  for (double& v : work) v = std::abs(v - r.disparity_px);
  r.spread_px = 1.4826 * MedianOf(work);
  // Standard error of a median: 1.2533 sigma / sqrt(n), with n the independent samples.
  const double independent = std::max(1.0, r.inliers / options.correlated_pixels);
  r.sigma_px = std::max(options.disparity_floor_px, 1.2533 * r.spread_px / std::sqrt(independent));
  return r;
}

}  // namespace anthesis::vision
