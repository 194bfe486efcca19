// Fuzzy C-means on grey levels (paper H, eqs 1-4; ALGORITHMS.md H1).
//
// HistogramFcm is paper H's fast FCM: it clusters the 256 grey levels k weighted by their pixel
// counts w(k) instead of every pixel. PixelFcm is the textbook pixel-wise FCM, kept as the
// baseline for speed and for identical labels: both minimise the same objective from the same
// start with the same stopping rule, so they give the same centres (to rounding) and labels.
//
// Iteration (Bezdek): centres from memberships (eq 3), memberships from centres (eq 4), until
// the largest membership change over the data is below epsilon. The initial centres are spread
// evenly over [min level, max level] present in the data, so the result is deterministic.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/thresholds.h"

namespace anthesis::vision {

struct FcmOptions {
  int clusters = 3;           // c, number of classes (paper H: 3)
  double fuzziness = 1.8;     // m > 1, membership exponent (paper H: 1.8)
  double epsilon = 0.001;     // stop when max |u_new - u_old| < epsilon (paper H: 0.001)
  int max_iterations = 500;   // safety cap; the result says whether it converged

  Status Validate() const;
};

struct FcmResult {
  std::vector<double> centres;          // cluster centres in grey levels, ascending
  std::array<uint8_t, 256> level_class{};  // class (index into centres) of each grey level
  int iterations = 0;                   // centre/membership updates performed
  bool converged = false;               // max membership change fell below epsilon
  double objective = 0.0;               // J(U, V) of eq 1 at the end (pixel units)
};

// Fast FCM on a 256-bin histogram (weights w(k) = pixel counts). Fails when the histogram has
// fewer distinct non-empty levels than clusters (e.g. an all-black image).
Expected<FcmResult> HistogramFcm(const Histogram256& histogram, const FcmOptions& options);

struct PixelFcmResult {
  std::vector<double> centres;  // ascending, grey levels
  cv::Mat labels;               // CV_8UC1, class of each pixel (index into centres)
  int iterations = 0;
  bool converged = false;
  double objective = 0.0;
};

// Pixel-wise FCM on every pixel of grey (CV_8UC1): the slow baseline.
Expected<PixelFcmResult> PixelFcm(const cv::Mat& grey, const FcmOptions& options);

// Class image from a per-level class table. grey: CV_8UC1; returns CV_8UC1.
Expected<cv::Mat> LabelLevels(const cv::Mat& grey, const std::array<uint8_t, 256>& level_class);

}  // namespace anthesis::vision
