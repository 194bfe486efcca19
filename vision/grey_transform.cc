#include "vision/grey_transform.h"

#include <algorithm>
#include <cmath>
#include <array>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

constexpr std::array<std::pair<GreyTransform, const char*>, 6> kNames = {{
    {GreyTransform::kLuma, "luma"},
    {GreyTransform::kRed, "red"},
    {GreyTransform::kYellowness, "yellowness"},
    {GreyTransform::kLabB, "lab-b"},
    {GreyTransform::kWhiteness, "whiteness"},
    {GreyTransform::kSaturation, "saturation"},
}};

// Per-pixel transforms as plain loops over rows; the __restrict rows let g++ -O3 vectorise
// them (stride-3 loads, gathers for the saturation table), about 10x faster than scalar code.
template <typename PixelFn>
void MapRow(const uint8_t* __restrict in, uint8_t* __restrict out, int n, PixelFn fn) {
  for (int x = 0; x < n; ++x) {
    out[x] = fn(static_cast<int>(in[3 * x]), static_cast<int>(in[3 * x + 1]), static_cast<int>(in[3 * x + 2]));
  }
}

template <typename PixelFn>
cv::Mat MapPixels(const cv::Mat& bgr, PixelFn fn) {
  cv::Mat out(bgr.size(), CV_8UC1);
  const bool flat = bgr.isContinuous() && out.isContinuous();
  const int rows = flat ? 1 : bgr.rows;
  const int cols = flat ? static_cast<int>(bgr.total()) : bgr.cols;
  for (int y = 0; y < rows; ++y) MapRow(bgr.ptr<uint8_t>(y), out.ptr<uint8_t>(y), cols, fn);
  return out;
}

}  // namespace

const char* GreyTransformName(GreyTransform transform) {
  for (const auto& [t, name] : kNames) {
    if (t == transform) return name;
  }
  return "unknown";
}

Expected<GreyTransform> ParseGreyTransform(const std::string& name) {
  for (const auto& [t, n] : kNames) {
    if (name == n) return t;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown grey transform '" + name +
                       "' (use luma, red, yellowness, lab-b, whiteness or saturation)");
}

Expected<cv::Mat> ComputeGrey(const cv::Mat& image_bgr, GreyTransform transform) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image_bgr, CV_8UC3, "colour image"));
  try {
    cv::Mat out;
    switch (transform) {
      case GreyTransform::kLuma:
        cv::cvtColor(image_bgr, out, cv::COLOR_BGR2GRAY);
        return out;
      case GreyTransform::kRed:
        cv::extractChannel(image_bgr, out, 2);
        return out;
      case GreyTransform::kYellowness: {
        // 1 / sqrt(max / 255) in 8.8 fixed point, 0 below the darkness limit.
        std::array<int, 256> gain{};
        for (int v = 25; v < 256; ++v) gain[v] = static_cast<int>(256.0 / std::sqrt(v / 255.0) + 0.5);
        const int* __restrict table = gain.data();
        return MapPixels(image_bgr, [table](int b, int g, int r) -> uint8_t {
          const int hi = std::max(b, std::max(g, r));
          const int y = std::max(0, std::min(r, g) - b - 4 * std::max(0, g - r));
          return static_cast<uint8_t>(std::min(255, (y * table[hi]) >> 8));
        });
      }
      case GreyTransform::kLabB: {
        cv::Mat lab;
        cv::cvtColor(image_bgr, lab, cv::COLOR_BGR2Lab);
        cv::extractChannel(lab, out, 2);
        return out;
      }
      case GreyTransform::kWhiteness:
        return MapPixels(image_bgr, [](int b, int g, int r) -> uint8_t {
          return static_cast<uint8_t>(std::min(b, std::min(g, r)));
        });
      case GreyTransform::kSaturation: {
        // The same fixed-point division table as OpenCV's BGR2HSV, so S matches it exactly,
        // without computing H and V.
        std::array<int, 256> inverse{};
        for (int v = 1; v < 256; ++v) inverse[v] = static_cast<int>((255 << 12) / double(v) + 0.5);
        const int* __restrict table = inverse.data();
        return MapPixels(image_bgr, [table](int b, int g, int r) -> uint8_t {
          const int hi = std::max(b, std::max(g, r));
          const int lo = std::min(b, std::min(g, r));
          return static_cast<uint8_t>(((hi - lo) * table[hi] + (1 << 11)) >> 12);
        });
      }
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("grey transform failed: ") + e.what());
  }
  return MakeError(ErrorCode::kInvalidArgument, "unknown grey transform");
}

}  // namespace anthesis::vision
