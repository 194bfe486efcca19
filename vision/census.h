// Census transform (paper C, eqs 22-24): each pixel becomes a bit string saying which of its
// window neighbours are at least as bright as it is; matching cost = Hamming distance.
// Descriptors are 64-bit, so the window may hold at most 65 pixels (9x7 = 63, 7x9, 5x13, ...).
#pragma once

#include <bit>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct CensusOptions {
  int window_width = 9;   // odd, >= 3; pixels across the window
  int window_height = 7;  // odd, >= 3; pixels down the window
  int threads = 2;        // worker threads (rows are split between them); 0 = all cores

  // Odd sizes >= 3 with window_width * window_height - 1 <= 64 bits, threads >= 0.
  Status Validate() const;
  int BitCount() const { return window_width * window_height - 1; }
};

// One 64-bit descriptor per pixel, row-major. Bit k (k = 0 is the least significant) belongs
// to the k-th neighbour in row-major window order with the centre left out (its own bit
// would always be 1): bit k = 1 when centre <= neighbour k (eq 23). Neighbours outside the
// image take the value of the nearest border pixel. Unused high bits are 0.
struct CensusImage {
  int width = 0;
  int height = 0;
  int bit_count = 0;  // bits in use (window pixels - 1)
  std::vector<uint64_t> bits;

  uint64_t At(int x, int y) const { return bits[static_cast<size_t>(y) * width + x]; }
  const uint64_t* Row(int y) const { return bits.data() + static_cast<size_t>(y) * width; }
};

// Census transform of an 8-bit grey image (CV_8UC1).
Expected<CensusImage> CensusTransform(const cv::Mat& gray, const CensusOptions& options = {});

// Matching cost of two descriptors (eq 24): the number of differing bits.
inline int HammingDistance(uint64_t a, uint64_t b) { return std::popcount(a ^ b); }

}  // namespace anthesis::vision
