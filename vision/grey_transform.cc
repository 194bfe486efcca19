#include "vision/grey_transform.h"

#include <algorithm>
#include <cmath>
#include <array>
#include <cstddef>
#include <type_traits>
#include <utility>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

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

#if defined(__AVX2__)
// AVX2: 16 pixels at a time, the channels split by byte shuffles (three 16-byte loads), the
// arithmetic in 16-bit (yellowness) or 32-bit (saturation) lanes with the same integer
// operations as the scalar functions, so every level is the same (GreyTransforms tests).

// B, G and R of the 16 pixels at `in` (48 bytes).
struct Channels16 {
  __m128i b, g, r;
};

inline Channels16 LoadChannels16(const uint8_t* in) {
  // Byte k of the 48 is pixel k / 3's channel k % 3, in load k / 16 at k % 16: per channel
  // and load, the shuffle that brings those bytes to their pixel's place (-1: zero).
  struct Masks {
    alignas(16) int8_t m[3][3][16];
  };
  static const Masks masks = [] {
    Masks t{};
    for (int c = 0; c < 3; ++c) {
      for (int l = 0; l < 3; ++l) {
        for (int p = 0; p < 16; ++p) {
          const int k = 3 * p + c;
          t.m[c][l][p] = static_cast<int8_t>(k / 16 == l ? k % 16 : -1);
        }
      }
    }
    return t;
  }();
  const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in));
  const __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + 16));
  const __m128i a2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + 32));
  Channels16 out;
  __m128i* dst[3] = {&out.b, &out.g, &out.r};
  for (int c = 0; c < 3; ++c) {
    const __m128i* m = reinterpret_cast<const __m128i*>(masks.m[c]);
    *dst[c] = _mm_or_si128(_mm_or_si128(_mm_shuffle_epi8(a0, _mm_load_si128(m)), _mm_shuffle_epi8(a1, _mm_load_si128(m + 1))),
                           _mm_shuffle_epi8(a2, _mm_load_si128(m + 2)));
  }
  return out;
}

// 16 levels of a 256-entry int table (values < 2^15) indexed by 16 bytes, as 16-bit lanes.
inline __m256i Lookup16(const int* table, __m128i index) {
  const __m256i lo = _mm256_i32gather_epi32(table, _mm256_cvtepu8_epi32(index), 4);
  const __m256i hi = _mm256_i32gather_epi32(table, _mm256_cvtepu8_epi32(_mm_srli_si128(index, 8)), 4);
  return _mm256_permute4x64_epi64(_mm256_packus_epi32(lo, hi), 0xd8);  // back in pixel order
}

// Yellowness of 16 pixels: max(0, min(r, g) - b - 4 max(0, g - r)) * gain[max] >> 8, at most 255.
inline __m128i Yellowness16(const uint8_t* in, const int* gain) {
  const Channels16 px = LoadChannels16(in);
  const __m256i b = _mm256_cvtepu8_epi16(px.b);
  const __m256i g = _mm256_cvtepu8_epi16(px.g);
  const __m256i r = _mm256_cvtepu8_epi16(px.r);
  const __m256i zero = _mm256_setzero_si256();
  const __m256i green_excess = _mm256_slli_epi16(_mm256_max_epi16(_mm256_sub_epi16(g, r), zero), 2);
  const __m256i y = _mm256_max_epi16(_mm256_sub_epi16(_mm256_sub_epi16(_mm256_min_epi16(r, g), b), green_excess), zero);
  if (_mm256_testz_si256(y, y)) return _mm_setzero_si128();  // no yellow (most of a frame)
  const __m256i t = Lookup16(gain, _mm_max_epu8(px.b, _mm_max_epu8(px.g, px.r)));
  // y * t < 2^18: (high 16 bits << 8) | (low 16 bits >> 8) is the product >> 8 (< 2^10).
  const __m256i shifted = _mm256_or_si256(_mm256_slli_epi16(_mm256_mulhi_epu16(y, t), 8),
                                          _mm256_srli_epi16(_mm256_mullo_epi16(y, t), 8));
  return _mm_packus_epi16(_mm256_castsi256_si128(shifted), _mm256_extracti128_si256(shifted, 1));  // min 255
}

inline __m128i Whiteness16(const uint8_t* in) {
  const Channels16 px = LoadChannels16(in);
  return _mm_min_epu8(px.b, _mm_min_epu8(px.g, px.r));
}

// Saturation of 8 pixels (32-bit lanes): ((max - min) * inverse[max] + 2^11) >> 12.
inline __m256i Saturation8(__m128i hi, __m128i lo, const int* inverse) {
  const __m256i h = _mm256_cvtepu8_epi32(hi);
  const __m256i spread = _mm256_sub_epi32(h, _mm256_cvtepu8_epi32(lo));
  const __m256i inv = _mm256_i32gather_epi32(inverse, h, 4);
  return _mm256_srli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(spread, inv), _mm256_set1_epi32(1 << 11)), 12);
}

inline __m128i Saturation16(const uint8_t* in, const int* inverse) {
  const Channels16 px = LoadChannels16(in);
  const __m128i hi = _mm_max_epu8(px.b, _mm_max_epu8(px.g, px.r));
  const __m128i lo = _mm_min_epu8(px.b, _mm_min_epu8(px.g, px.r));
  const __m256i s0 = Saturation8(hi, lo, inverse);
  const __m256i s1 = Saturation8(_mm_srli_si128(hi, 8), _mm_srli_si128(lo, 8), inverse);
  // Levels <= 255: pack to 16 then 8 bits without saturating anything.
  const __m256i s16 = _mm256_permute4x64_epi64(_mm256_packus_epi32(s0, s1), 0xd8);
  return _mm_packus_epi16(_mm256_castsi256_si128(s16), _mm256_extracti128_si256(s16, 1));
}
#endif

// Every pixel through fn; vector16(in, out) does 16 pixels at once where given (AVX2), the
// row's last < 16 pixels go through fn (the 48-byte loads stay inside the row).
template <typename PixelFn, typename VectorFn>
cv::Mat MapPixels(const cv::Mat& bgr, PixelFn fn, VectorFn vector16) {
  cv::Mat out(bgr.size(), CV_8UC1);
  const bool flat = bgr.isContinuous() && out.isContinuous();
  const int rows = flat ? 1 : bgr.rows;
  const int cols = flat ? static_cast<int>(bgr.total()) : bgr.cols;
  for (int y = 0; y < rows; ++y) {
    const uint8_t* in = bgr.ptr<uint8_t>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    int x = 0;
    if constexpr (!std::is_same_v<VectorFn, std::nullptr_t>) {
      for (; x + 16 <= cols; x += 16) vector16(in + 3 * x, o + x);
    }
    MapRow(in + 3 * x, o + x, cols - x, fn);
  }
  return out;
}

template <typename PixelFn>
cv::Mat MapPixels(const cv::Mat& bgr, PixelFn fn) {
  return MapPixels(bgr, fn, nullptr);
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
        const auto pixel = [table](int b, int g, int r) -> uint8_t {
          const int hi = std::max(b, std::max(g, r));
          const int y = std::max(0, std::min(r, g) - b - 4 * std::max(0, g - r));
          return static_cast<uint8_t>(std::min(255, (y * table[hi]) >> 8));
        };
#if defined(__AVX2__)
        return MapPixels(image_bgr, pixel, [table](const uint8_t* in, uint8_t* out) {
          _mm_storeu_si128(reinterpret_cast<__m128i*>(out), Yellowness16(in, table));
        });
#else
        return MapPixels(image_bgr, pixel);
#endif
      }
      case GreyTransform::kLabB: {
        cv::Mat lab;
        cv::cvtColor(image_bgr, lab, cv::COLOR_BGR2Lab);
        cv::extractChannel(lab, out, 2);
        return out;
      }
      case GreyTransform::kWhiteness: {
        const auto pixel = [](int b, int g, int r) -> uint8_t { return static_cast<uint8_t>(std::min(b, std::min(g, r))); };
#if defined(__AVX2__)
        return MapPixels(image_bgr, pixel, [](const uint8_t* in, uint8_t* out) {
          _mm_storeu_si128(reinterpret_cast<__m128i*>(out), Whiteness16(in));
        });
#else
        return MapPixels(image_bgr, pixel);
#endif
      }
      case GreyTransform::kSaturation: {
        // The same fixed-point division table as OpenCV's BGR2HSV, so S matches it exactly,
        // without computing H and V.
        std::array<int, 256> inverse{};
        for (int v = 1; v < 256; ++v) inverse[v] = static_cast<int>((255 << 12) / double(v) + 0.5);
        const int* __restrict table = inverse.data();
        const auto pixel = [table](int b, int g, int r) -> uint8_t {
          const int hi = std::max(b, std::max(g, r));
          const int lo = std::min(b, std::min(g, r));
          return static_cast<uint8_t>(((hi - lo) * table[hi] + (1 << 11)) >> 12);
        };
#if defined(__AVX2__)
        return MapPixels(image_bgr, pixel, [table](const uint8_t* in, uint8_t* out) {
          _mm_storeu_si128(reinterpret_cast<__m128i*>(out), Saturation16(in, table));
        });
#else
        return MapPixels(image_bgr, pixel);
#endif
      }
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("grey transform failed: ") + e.what());
  }
  return MakeError(ErrorCode::kInvalidArgument, "unknown grey transform");
}

}  // namespace anthesis::vision
