#include "vision/disparity_visual.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

namespace anthesis::vision {

cv::Mat ColorizeDisparity(const cv::Mat& disparity, float max_disparity) {
  if (disparity.empty() || disparity.type() != CV_32FC1) return cv::Mat();
  float top = max_disparity;
  if (top <= 0.0f) {
    for (int y = 0; y < disparity.rows; ++y) {
      const float* d = disparity.ptr<float>(y);
      for (int x = 0; x < disparity.cols; ++x) {
        if (std::isfinite(d[x])) top = std::max(top, d[x]);
      }
    }
    if (top <= 0.0f) top = 1.0f;
  }
  cv::Mat grey(disparity.size(), CV_8UC1);
  cv::Mat invalid(disparity.size(), CV_8UC1);
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    uint8_t* g = grey.ptr<uint8_t>(y);
    uint8_t* m = invalid.ptr<uint8_t>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const bool ok = std::isfinite(d[x]);
      m[x] = ok ? 0 : 255;
      g[x] = ok ? cv::saturate_cast<uint8_t>(255.0f * std::clamp(d[x] / top, 0.0f, 1.0f)) : 0;
    }
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), invalid);
  return colour;
}

cv::Mat DisparityErrorMap(const cv::Mat& disparity, const cv::Mat& truth) {
  if (disparity.empty() || disparity.type() != CV_32FC1 || truth.size() != disparity.size() ||
      truth.type() != CV_32FC1) {
    return cv::Mat();
  }
  cv::Mat out(disparity.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* t = truth.ptr<float>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (!(std::isfinite(t[x]) && t[x] > 0.0f)) continue;
      const float e = std::isfinite(d[x]) ? std::abs(d[x] - t[x]) : 1e9f;
      o[x] = e <= 1.0f ? cv::Vec3b(128, 128, 128) : e <= 2.0f ? cv::Vec3b(0, 220, 255) : cv::Vec3b(0, 0, 255);
    }
  }
  return out;
}

}  // namespace anthesis::vision
