// Test hook of the census mode's two sweeps (vision/disparity.cc).
#pragma once

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/disparity.h"

namespace anthesis::vision::internal {

// The census mode's result for two grey images of the same size (min disparity 0, max
// disparity < width), with its two sweeps run one after the other on the calling thread and
// the top-down one claiming at most `top_rows` rows (0 .. height): the sweeps meet at that row,
// wherever a test puts it, rather than wherever the threads' timing does.
Expected<DisparityResult> CensusSweepsMeetingAt(const cv::Mat& left, const cv::Mat& right,
                                                const DisparityOptions& options, int top_rows);

}  // namespace anthesis::vision::internal
