#include "vision/disparity_metrics.h"

#include <cmath>

#include "vision/image_checks.h"

namespace anthesis::vision {

Expected<DisparityScore> ScoreDisparity(const cv::Mat& disparity, const cv::Mat& ground_truth,
                                        const cv::Mat& mask) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(disparity, CV_32FC1, "disparity map"));
  ANTHESIS_RETURN_IF_ERROR(CheckImage(ground_truth, CV_32FC1, "ground-truth disparity"));
  ANTHESIS_RETURN_IF_ERROR(CheckSameSize(disparity, ground_truth, "disparity and ground truth"));
  if (!mask.empty()) {
    ANTHESIS_RETURN_IF_ERROR(CheckImage(mask, CV_8UC1, "score mask"));
    ANTHESIS_RETURN_IF_ERROR(CheckSameSize(mask, disparity, "score mask and disparity"));
  }
  DisparityScore score;
  size_t bad1 = 0;
  size_t bad2 = 0;
  size_t valid = 0;
  double abs_sum = 0.0;
  double sq_sum = 0.0;
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* g = ground_truth.ptr<float>(y);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (!(std::isfinite(g[x]) && g[x] > 0.0f)) continue;
      if (m != nullptr && m[x] == 0) continue;
      ++score.scored_pixels;
      if (!std::isfinite(d[x])) {
        ++bad1;
        ++bad2;
        continue;
      }
      ++valid;
      const double e = std::abs(static_cast<double>(d[x]) - g[x]);
      abs_sum += e;
      sq_sum += e * e;
      if (e > 1.0) ++bad1;
      if (e > 2.0) ++bad2;
    }
  }
  if (score.scored_pixels == 0) {
    return MakeError(ErrorCode::kInvalidArgument, "ground truth has no known pixels to score");
  }
  const auto n = static_cast<double>(score.scored_pixels);
  score.bad1 = static_cast<double>(bad1) / n;
  score.bad2 = static_cast<double>(bad2) / n;
  score.density = static_cast<double>(valid) / n;
  if (valid > 0) {
    score.mean_abs_error_px = abs_sum / static_cast<double>(valid);
    score.rms_error_px = std::sqrt(sq_sum / static_cast<double>(valid));
  }
  return score;
}

}  // namespace anthesis::vision
