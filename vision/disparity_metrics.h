// Scores a disparity map against ground truth the Middlebury way: bad-1 / bad-2 = share of
// scored pixels whose disparity is off by more than 1 / 2 px, an invalid output counting as bad.
#pragma once

#include <cstddef>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct DisparityScore {
  size_t scored_pixels = 0;  // pixels with known ground truth (finite and > 0)
  double bad1 = 0.0;         // share (0..1) of scored pixels with |d - gt| > 1 px or invalid
  double bad2 = 0.0;         // same with 2 px
  double density = 0.0;      // share of scored pixels with a valid (finite) disparity
  double mean_abs_error_px = 0.0;  // over scored pixels with a valid disparity
  double rms_error_px = 0.0;       // same, root mean square
};

// disparity and ground_truth: CV_32FC1 px of the same size. Ground truth <= 0 or non-finite
// means unknown and is left out. Optionally only where mask != 0 (CV_8UC1).
Expected<DisparityScore> ScoreDisparity(const cv::Mat& disparity, const cv::Mat& ground_truth,
                                        const cv::Mat& mask = cv::Mat());

}  // namespace anthesis::vision
