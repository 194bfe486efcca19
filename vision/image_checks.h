// Input checks every vision entry point runs first, so bad images become errors, not crashes.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

// Checks the image is non-empty, 2D, and of the given OpenCV type (e.g. CV_8UC3 BGR).
// `what` names the argument in the message ("left image").
Status CheckImage(const cv::Mat& image, int expected_type, const std::string& what);

// Same size as `reference` (both already checked).
Status CheckSameSize(const cv::Mat& a, const cv::Mat& b, const std::string& what);

// Human-readable OpenCV type, e.g. "8UC3".
std::string TypeName(int type);

}  // namespace anthesis::vision
