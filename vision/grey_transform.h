// Colour-to-grey transforms the threshold methods run on. Paper C does not say which grey image
// its thresholds use; these are the candidates we compared (docs/vision-2d.md reports the
// choice per species and the measurements behind it).
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

enum class GreyTransform {
  kLuma,        // BT.601 luma, cv::COLOR_BGR2GRAY: 0.299 R + 0.587 G + 0.114 B
  kRed,         // the R channel alone
  kYellowness,  // y = min(R, G) - B - 4 max(0, G - R) (yellow minus blue, minus a strong
                // penalty when green exceeds red, as on yellow-green leaves), divided by
                // sqrt(max(R, G, B) / 255) so shaded petals keep most of their value; 0 where
                // y <= 0 or max(R, G, B) < 25 (too dark to tell a colour); clamped to 255
  kLabB,        // CIE L*a*b* b* (yellow-blue axis), 8-bit OpenCV scaling (128 = neutral)
  kWhiteness,   // min(R, G, B): high only where all three channels are bright
  kSaturation,  // HSV saturation (max - min) / max, 0..255 as OpenCV computes it
};

const char* GreyTransformName(GreyTransform transform);
Expected<GreyTransform> ParseGreyTransform(const std::string& name);

// image_bgr: CV_8UC3 BGR. Returns CV_8UC1 of the same size.
Expected<cv::Mat> ComputeGrey(const cv::Mat& image_bgr, GreyTransform transform);

}  // namespace anthesis::vision
