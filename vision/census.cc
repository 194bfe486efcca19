#include "vision/census.h"

#include <algorithm>
#include <array>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "vision/image_checks.h"
#include "vision/internal/parallel.h"
#include "vision/internal/stereo_kernels.h"

namespace anthesis::vision {

Status CensusOptions::Validate() const {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  if (window_width < 3 || window_width % 2 == 0 || window_height < 3 || window_height % 2 == 0) {
    return bad("census window must have odd sides of at least 3 (got " + std::to_string(window_width) +
               "x" + std::to_string(window_height) + ")");
  }
  if (BitCount() > 64) {
    return bad("census window " + std::to_string(window_width) + "x" + std::to_string(window_height) +
               " needs " + std::to_string(BitCount()) + " bits; descriptors hold 64 (e.g. 9x7)");
  }
  if (threads < 0) return bad("census threads must be >= 0");
  return Status::Ok();
}

namespace {

// Eight comparisons of the centre row against eight neighbour rows, one bit each, for a row
// of pixels: written so the compiler vectorises it over x (64 pixels per AVX-512 op). Forced
// inline: GCC called it from the two CensusRowsOf instantiations (+0.4 M instructions per
// 640x480 pair).
[[gnu::always_inline]] inline void CompareGroup(const uint8_t* centre, const std::array<const uint8_t*, 8>& n,
                                                uint8_t mask, int width, uint8_t* out) {
  const uint8_t* n0 = n[0];
  const uint8_t* n1 = n[1];
  const uint8_t* n2 = n[2];
  const uint8_t* n3 = n[3];
  const uint8_t* n4 = n[4];
  const uint8_t* n5 = n[5];
  const uint8_t* n6 = n[6];
  const uint8_t* n7 = n[7];
#if defined(__AVX2__)
  if (width >= 32) {
    // 32 pixels at a time, the last block overlapping the one before it where the row is not
    // a multiple of 32 (the same bytes written again): the compiler's loop finished such rows
    // one pixel at a time, most of a locator crop's census (rows of 60-190 pixels).
    // c <= v as min(c, v) == c.
    const __m256i keep = _mm256_set1_epi8(static_cast<char>(mask));
    auto block = [&](int x) {
      const __m256i c = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(centre + x));
      __m256i b = _mm256_setzero_si256();
      for (int j = 0; j < 8; ++j) {
        const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(n[j] + x));
        const __m256i le = _mm256_cmpeq_epi8(_mm256_min_epu8(c, v), c);
        b = _mm256_or_si256(b, _mm256_and_si256(le, _mm256_set1_epi8(static_cast<char>(1u << j))));
      }
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + x), _mm256_and_si256(b, keep));
    };
    int x = 0;
    for (; x + 32 <= width; x += 32) block(x);
    if (x < width) block(width - 32);
    return;
  }
#endif
  for (int x = 0; x < width; ++x) {
    const uint8_t c = centre[x];
    const uint8_t b = static_cast<uint8_t>((c <= n0[x]) | (c <= n1[x]) << 1 | (c <= n2[x]) << 2 |
                                           (c <= n3[x]) << 3 | (c <= n4[x]) << 4 | (c <= n5[x]) << 5 |
                                           (c <= n6[x]) << 6 | (c <= n7[x]) << 7);
    out[x] = b & mask;
  }
}

}  // namespace

namespace internal {

void CensusPrepare(const cv::Mat& gray, const CensusOptions& options, cv::Mat& padded, CensusImage& result) {
  const int rx = options.window_width / 2;
  const int ry = options.window_height / 2;
  cv::copyMakeBorder(gray, padded, ry, ry, rx, rx, cv::BORDER_REPLICATE);
  result.width = gray.cols;
  result.height = gray.rows;
  result.bit_count = options.BitCount();
  result.bits.resize(static_cast<size_t>(gray.cols) * gray.rows);
}

void CensusRows(const cv::Mat& padded, const CensusOptions& options, CensusImage& result, int y_begin, int y_end) {
  CensusRowsInto(padded, options, result.width, y_begin, y_end,
                 result.bits.data() + static_cast<size_t>(y_begin) * result.width);
}

namespace {

template <bool kReversed>
void CensusRowsOf(const cv::Mat& padded, const CensusOptions& options, int width, int y_begin, int y_end,
                  uint64_t* out_rows) {
  const int rx = options.window_width / 2;
  const int ry = options.window_height / 2;

  // Neighbour offsets in row-major window order without the centre (at most 64: Validate).
  std::array<cv::Point, 64> offset_storage;
  size_t offset_count = 0;
  for (int dy = -ry; dy <= ry; ++dy) {
    for (int dx = -rx; dx <= rx; ++dx) {
      if ((dx != 0 || dy != 0) && offset_count < offset_storage.size()) offset_storage[offset_count++] = {dx, dy};
    }
  }
  const std::span<const cv::Point> offsets(offset_storage.data(), offset_count);
  const int groups = static_cast<int>((offsets.size() + 7) / 8);

  {
    // The byte planes, kept per thread (the census mode calls this for a few rows at a time);
    // planes past the last group stay zero.
    thread_local std::vector<uint8_t> planes;
    planes.resize(static_cast<size_t>(8) * width);
    std::fill(planes.begin() + static_cast<size_t>(groups) * width, planes.end(), uint8_t{0});
    for (int y = y_begin; y < y_end; ++y) {
      const uint8_t* centre = padded.ptr<uint8_t>(y + ry) + rx;
      for (int g = 0; g < groups; ++g) {
        std::array<const uint8_t*, 8> n{};
        uint8_t mask = 0;
        for (int j = 0; j < 8; ++j) {
          const size_t k = static_cast<size_t>(g) * 8 + j;
          if (k < offsets.size()) {
            n[j] = padded.ptr<uint8_t>(y + ry + offsets[k].y) + rx + offsets[k].x;
            mask = static_cast<uint8_t>(mask | (1u << j));
          } else {
            n[j] = centre;  // padding comparisons, masked off below
          }
        }
        CompareGroup(centre, n, mask, width, planes.data() + static_cast<size_t>(g) * width);
      }
      // Interleave the byte planes: plane g holds bits 8g .. 8g+7 of every descriptor.
      uint64_t* out = out_rows + static_cast<size_t>(y - y_begin) * width;
      const uint8_t* p[8];
      for (int g = 0; g < 8; ++g) p[g] = planes.data() + static_cast<size_t>(g) * width;
      int x = 0;
#if defined(__SSE2__)
      // 16 descriptors at a time by three rounds of byte, 16-bit and 32-bit interleaves (the
      // compiler widened every plane byte to 64 bits and shifted it into place instead); the
      // last block overlaps the one before it where the row is not a multiple of 16 (the same
      // descriptors written again) instead of a pixel-by-pixel tail.
      auto block = [&](int x) {
        __m128i v[8];
        for (int g = 0; g < 8; ++g) v[g] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p[g] + x));
        __m128i pairs[8];  // bytes 2k, 2k + 1 of descriptors 0-7 (even entries) and 8-15 (odd ones)
        for (int k = 0; k < 4; ++k) {
          pairs[2 * k] = _mm_unpacklo_epi8(v[2 * k], v[2 * k + 1]);
          pairs[2 * k + 1] = _mm_unpackhi_epi8(v[2 * k], v[2 * k + 1]);
        }
        for (int half = 0; half < 2; ++half) {
          // Bytes 0-3 and 4-7 of descriptors 8 half + 0..3 (lo) and 8 half + 4..7 (hi).
          const __m128i low_lo = _mm_unpacklo_epi16(pairs[half], pairs[2 + half]);
          const __m128i low_hi = _mm_unpackhi_epi16(pairs[half], pairs[2 + half]);
          const __m128i high_lo = _mm_unpacklo_epi16(pairs[4 + half], pairs[6 + half]);
          const __m128i high_hi = _mm_unpackhi_epi16(pairs[4 + half], pairs[6 + half]);
          // Descriptors c and c + 1; reversed, they go to width - 1 - c and width - 2 - c.
          auto put = [&](int c, __m128i two) {
            if constexpr (kReversed) {
              _mm_storeu_si128(reinterpret_cast<__m128i*>(out + width - 2 - c), _mm_shuffle_epi32(two, 0x4E));
            } else {
              _mm_storeu_si128(reinterpret_cast<__m128i*>(out + c), two);
            }
          };
          const int c = x + 8 * half;
          put(c, _mm_unpacklo_epi32(low_lo, high_lo));
          put(c + 2, _mm_unpackhi_epi32(low_lo, high_lo));
          put(c + 4, _mm_unpacklo_epi32(low_hi, high_hi));
          put(c + 6, _mm_unpackhi_epi32(low_hi, high_hi));
        }
      };
      for (; x + 16 <= width; x += 16) block(x);
      if (x < width && width >= 16) {
        block(width - 16);
        x = width;
      }
#endif
      for (; x < width; ++x) {
        out[kReversed ? width - 1 - x : x] = static_cast<uint64_t>(p[0][x]) | static_cast<uint64_t>(p[1][x]) << 8 |
                 static_cast<uint64_t>(p[2][x]) << 16 | static_cast<uint64_t>(p[3][x]) << 24 |
                 static_cast<uint64_t>(p[4][x]) << 32 | static_cast<uint64_t>(p[5][x]) << 40 |
                 static_cast<uint64_t>(p[6][x]) << 48 | static_cast<uint64_t>(p[7][x]) << 56;
      }
    }
  }
}

}  // namespace

void CensusRowsInto(const cv::Mat& padded, const CensusOptions& options, int width, int y_begin, int y_end,
                    uint64_t* out, bool reversed) {
  if (reversed) {
    CensusRowsOf<true>(padded, options, width, y_begin, y_end, out);
  } else {
    CensusRowsOf<false>(padded, options, width, y_begin, y_end, out);
  }
}

void CensusInto(const cv::Mat& gray, const CensusOptions& options, cv::Mat& padded, CensusImage& result) {
  CensusPrepare(gray, options, padded, result);
  ParallelRanges(gray.rows, options.threads, [&](int y_begin, int y_end, int) {
    CensusRows(padded, options, result, y_begin, y_end);
  });
}

}  // namespace internal

Expected<CensusImage> CensusTransform(const cv::Mat& gray, const CensusOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(gray, CV_8UC1, "census input image"));
  CensusImage result;
  cv::Mat padded;
  try {
    internal::CensusInto(gray, options, padded, result);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("census transform failed: ") + e.what());
  }
  return result;
}

}  // namespace anthesis::vision
