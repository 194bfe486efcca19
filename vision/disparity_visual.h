// Pictures of disparity maps for people: a colour map (near = warm) with invalid pixels black,
// and an error map against ground truth.
#pragma once

#include <opencv2/core.hpp>

namespace anthesis::vision {

// CV_8UC3 BGR picture of a CV_32FC1 disparity map: 0 .. max_disparity through the TURBO
// colour map, invalid (non-finite) pixels black. max_disparity <= 0: the map's own maximum.
cv::Mat ColorizeDisparity(const cv::Mat& disparity, float max_disparity = 0.0f);

// CV_8UC3 BGR picture of |disparity - truth|: grey where within 1 px, yellow 1-2 px, red
// beyond 2 px or invalid, black where the truth is unknown (<= 0 or non-finite).
cv::Mat DisparityErrorMap(const cv::Mat& disparity, const cv::Mat& truth);

}  // namespace anthesis::vision
