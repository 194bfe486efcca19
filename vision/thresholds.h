// Histogram thresholds: paper C's two-level and global thresholds (eqs 1-7, read as corrected in
// ALGORITHMS.md C1) and Otsu's threshold, the paper's baseline. Pure functions of a 256-bin
// grey-level histogram, so they can be checked by hand.
#pragma once

#include <array>
#include <cstdint>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

// Pixel counts per grey level 0..255 (doubles, so weighted histograms fit too).
using Histogram256 = std::array<double, 256>;

// image: CV_8UC1. mask: empty (all pixels) or CV_8UC1 of the same size (non-zero = counted).
Expected<Histogram256> ComputeHistogram(const cv::Mat& image, const cv::Mat& mask = cv::Mat());

struct TwoLevelThresholds {
  double lambda_a = 0.0;     // mean grey level of the image (eq 1)
  double lambda_g = 0.0;     // mean absolute deviation from lambda_a (eq 3, absolute value)
  double mu1 = 0.0;          // lambda_a - lambda_g: upper bound of class k1 = [0, mu1] (eq 4)
  double mu2 = 0.0;          // lambda_a + lambda_g: upper bound of class k2 = (mu1, mu2] (eq 4)
  double mass_lower = 0.0;   // sum of p(i) for i = round(mu1) .. round(lambda_a) (eq 7, left)
  double mass_upper = 0.0;   // sum of p(i) for i = round(lambda_a) .. round(mu2) (eq 7, right)
  double global = 0.0;       // T (eq 7): mu1 when mass_lower < mass_upper, else mu2
  bool global_is_mu1 = false;  // which of the two thresholds T is
};

// Fails on an empty histogram (no pixels) or one with negative/non-finite counts.
Expected<TwoLevelThresholds> ComputeTwoLevelThresholds(const Histogram256& histogram);

// Otsu's threshold t: the level maximising the between-class variance of [0, t] and (t, 255].
// Pixels > t are the bright class (cv::threshold's convention). Fails on an empty histogram.
Expected<int> OtsuThreshold(const Histogram256& histogram);

// Bright-class mask: 255 where grey > threshold, else 0. grey: CV_8UC1.
Expected<cv::Mat> ThresholdAbove(const cv::Mat& grey, double threshold);

// Three-class labels of eq 5: 0 = k1 [0, mu1], 1 = k2 (mu1, mu2], 2 = k3 (mu2, 255]. CV_8UC1.
Expected<cv::Mat> ClassifyTwoLevel(const cv::Mat& grey, const TwoLevelThresholds& thresholds);

}  // namespace anthesis::vision
