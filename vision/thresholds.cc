#include "vision/thresholds.h"

#include <cmath>
#include <cstring>
#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

Status CheckHistogram(const Histogram256& histogram, double* total) {
  double sum = 0.0;
  for (double n : histogram) {
    if (!std::isfinite(n) || n < 0.0) {
      return MakeError(ErrorCode::kInvalidArgument, "histogram has a negative or non-finite count");
    }
    sum += n;
  }
  if (sum <= 0.0) return MakeError(ErrorCode::kInvalidArgument, "histogram is empty (no pixels)");
  *total = sum;
  return Status::Ok();
}

int RoundLevel(double level) { return std::clamp(static_cast<int>(std::lround(level)), 0, 255); }

}  // namespace

Expected<Histogram256> ComputeHistogram(const cv::Mat& image, const cv::Mat& mask) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image, CV_8UC1, "grey image"));
  if (!mask.empty()) {
    ANTHESIS_RETURN_IF_ERROR(CheckImage(mask, CV_8UC1, "mask"));
    ANTHESIS_RETURN_IF_ERROR(CheckSameSize(image, mask, "grey image and mask"));
  }
  // Four partial histograms break the store-to-load dependency on repeated levels.
  std::array<std::array<uint32_t, 256>, 4> partial{};
  uint32_t zeros = 0;
  for (int y = 0; y < image.rows; ++y) {
    const uint8_t* p = image.ptr<uint8_t>(y);
    if (mask.empty()) {
      int x = 0;
      for (; x + 32 <= image.cols; x += 32) {
        // Runs of level 0 (most of a yellowness or saturation image of leaves) counted 32 at
        // a time instead of one store per pixel to the same bin.
        uint64_t w[4];
        std::memcpy(w, p + x, sizeof w);
        if ((w[0] | w[1] | w[2] | w[3]) == 0) {
          zeros += 32;
          continue;
        }
        for (int k = 0; k < 32; k += 4) {
          ++partial[0][p[x + k]];
          ++partial[1][p[x + k + 1]];
          ++partial[2][p[x + k + 2]];
          ++partial[3][p[x + k + 3]];
        }
      }
      for (; x + 4 <= image.cols; x += 4) {
        ++partial[0][p[x]];
        ++partial[1][p[x + 1]];
        ++partial[2][p[x + 2]];
        ++partial[3][p[x + 3]];
      }
      for (; x < image.cols; ++x) ++partial[0][p[x]];
    } else {
      const uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < image.cols; ++x) {
        if (m[x] != 0) ++partial[x & 3][p[x]];
      }
    }
  }
  Histogram256 histogram{};
  for (int i = 0; i < 256; ++i) {
    histogram[i] = static_cast<double>(partial[0][i]) + partial[1][i] + partial[2][i] + partial[3][i];
  }
  histogram[0] += zeros;
  return histogram;
}

Expected<TwoLevelThresholds> ComputeTwoLevelThresholds(const Histogram256& histogram) {
  double total = 0.0;
  ANTHESIS_RETURN_IF_ERROR(CheckHistogram(histogram, &total));
  TwoLevelThresholds t;
  for (int i = 0; i < 256; ++i) t.lambda_a += i * histogram[i];
  t.lambda_a /= total;
  for (int i = 0; i < 256; ++i) t.lambda_g += std::abs(i - t.lambda_a) * histogram[i];
  t.lambda_g /= total;
  t.mu1 = t.lambda_a - t.lambda_g;
  t.mu2 = t.lambda_a + t.lambda_g;
  // Eq 7 with its typo fixed: the mass just below the mean against the mass just above it, on
  // the integer levels the rounded thresholds bound (both sums include the rounded mean).
  const int lo = RoundLevel(t.mu1);
  const int mid = RoundLevel(t.lambda_a);
  const int hi = RoundLevel(t.mu2);
  for (int i = lo; i <= mid; ++i) t.mass_lower += histogram[i] / total;
  for (int i = mid; i <= hi; ++i) t.mass_upper += histogram[i] / total;
  t.global_is_mu1 = t.mass_lower < t.mass_upper;
  t.global = t.global_is_mu1 ? t.mu1 : t.mu2;
  return t;
}

Expected<int> OtsuThreshold(const Histogram256& histogram) {
  double total = 0.0;
  ANTHESIS_RETURN_IF_ERROR(CheckHistogram(histogram, &total));
  double sum_all = 0.0;
  for (int i = 0; i < 256; ++i) sum_all += i * histogram[i];
  double weight_low = 0.0;
  double sum_low = 0.0;
  double best_variance = -1.0;
  int best = 0;
  for (int t = 0; t < 255; ++t) {
    weight_low += histogram[t];
    sum_low += t * histogram[t];
    const double weight_high = total - weight_low;
    if (weight_low <= 0.0 || weight_high <= 0.0) continue;
    const double mean_low = sum_low / weight_low;
    const double mean_high = (sum_all - sum_low) / weight_high;
    const double variance = weight_low * weight_high * (mean_low - mean_high) * (mean_low - mean_high);
    if (variance > best_variance) {
      best_variance = variance;
      best = t;
    }
  }
  return best;
}

Expected<cv::Mat> ThresholdAbove(const cv::Mat& grey, double threshold) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(grey, CV_8UC1, "grey image"));
  if (!std::isfinite(threshold)) {
    return MakeError(ErrorCode::kInvalidArgument, "threshold is not a finite number");
  }
  // grey > T for a real T is grey > floor(T) on integer levels.
  cv::Mat mask;
  cv::threshold(grey, mask, std::floor(threshold), 255, cv::THRESH_BINARY);
  return mask;
}

Expected<cv::Mat> ClassifyTwoLevel(const cv::Mat& grey, const TwoLevelThresholds& thresholds) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(grey, CV_8UC1, "grey image"));
  if (!std::isfinite(thresholds.mu1) || !std::isfinite(thresholds.mu2)) {
    return MakeError(ErrorCode::kInvalidArgument, "two-level thresholds are not finite");
  }
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) {
    lut.at<uint8_t>(i) = i <= thresholds.mu1 ? 0 : (i <= thresholds.mu2 ? 1 : 2);
  }
  cv::Mat labels;
  cv::LUT(grey, lut, labels);
  return labels;
}

}  // namespace anthesis::vision
