#include "vision/internal/stereo_kernels.h"

#include <algorithm>
#include <bit>
#include <limits>

namespace anthesis::vision::internal {

void HammingCostRow(const uint64_t* left, const uint64_t* right_reversed, int width,
                    int num_disparities, int stride, uint8_t invalid_cost, uint8_t* costs) {
  for (int x = 0; x < width; ++x) {
    uint8_t* __restrict c = costs + static_cast<size_t>(x) * stride;
    const uint64_t l = left[x];
    const uint64_t* __restrict r = right_reversed + (width - 1 - x);  // r[d] = right[x - d]
    const int valid = std::min(x + 1, num_disparities);
    for (int d = 0; d < valid; ++d) c[d] = static_cast<uint8_t>(std::popcount(l ^ r[d]));
    for (int d = valid; d < num_disparities; ++d) c[d] = invalid_cost;
  }
}

uint8_t* CostWindow::Slot(int k) const {
  const int window = 2 * radius_ + 1;
  const size_t row_size = static_cast<size_t>(left_->width) * stride_;
  return ring_.data() + row_size * static_cast<size_t>(((k % window) + window) % window);
}

void CostWindow::Compute(int k) {
  const int y = std::clamp(k, 0, left_->height - 1);
  HammingCostRow(left_->Row(y), right_reversed_->data() + static_cast<size_t>(y) * left_->width, left_->width,
                 n_, stride_, invalid_cost_, Slot(k));
}

void CostWindow::Start(const CensusImage& left, const std::vector<uint64_t>& right_reversed,
                       int num_disparities, int radius, int y, int step) {
  left_ = &left;
  right_reversed_ = &right_reversed;
  n_ = num_disparities;
  stride_ = CostStride(num_disparities);
  radius_ = radius;
  y_ = y;
  step_ = step;
  invalid_cost_ = static_cast<uint8_t>(left.bit_count);
  const size_t row_size = static_cast<size_t>(left.width) * stride_;
  ring_.resize(row_size * (2 * radius + 1));
  vertical_.assign(row_size, 0);
  for (int k = y - radius; k <= y + radius; ++k) {
    Compute(k);
    const uint8_t* __restrict c = Slot(k);
    uint16_t* __restrict v = vertical_.data();
    for (size_t i = 0; i < row_size; ++i) v[i] = static_cast<uint16_t>(v[i] + c[i]);
  }
}

void CostWindow::Advance() {
  // The leaving row's slot is the one the entering row reuses.
  const int leaving = y_ - step_ * radius_;
  const int entering = y_ + step_ * (radius_ + 1);
  const size_t row_size = static_cast<size_t>(left_->width) * stride_;
  uint16_t* __restrict v = vertical_.data();
  if (radius_ > 0) {
    const uint8_t* __restrict out = Slot(leaving);
    for (size_t i = 0; i < row_size; ++i) v[i] = static_cast<uint16_t>(v[i] - out[i]);
  }
  Compute(entering);
  const uint8_t* __restrict in = Slot(entering);
  if (radius_ > 0) {
    for (size_t i = 0; i < row_size; ++i) v[i] = static_cast<uint16_t>(v[i] + in[i]);
  } else {
    for (size_t i = 0; i < row_size; ++i) v[i] = in[i];
  }
  y_ += step_;
}

namespace {

// Offset of the cost minimum from d, in (-0.5, 0.5), from the costs at d-1, d, d+1.
inline float SubpixelOffset(SubpixelFit fit, float c_minus, float c0, float c_plus) {
  if (fit == SubpixelFit::kParabola) {
    const float curvature = c_minus - 2.0f * c0 + c_plus;
    if (curvature <= 0.0f) return 0.0f;
    return std::clamp(0.5f * (c_minus - c_plus) / curvature, -0.5f, 0.5f);
  }
  if (fit == SubpixelFit::kEquiangular) {
    const float slope = std::max(c_minus, c_plus) - c0;
    if (slope <= 0.0f) return 0.0f;
    return std::clamp(0.5f * (c_minus - c_plus) / slope, -0.5f, 0.5f);
  }
  return 0.0f;
}

}  // namespace

void SelectDisparityRow(const uint16_t* agg, int width, int stride, const WinnerOptions& options,
                        WinnerScratch& scratch, float* disparity_row, const uint16_t* local_vertical,
                        int local_radius) {
  const int n = options.num_disparities;
  constexpr uint32_t kNever = std::numeric_limits<uint32_t>::max();
  const float kInvalid = std::numeric_limits<float>::infinity();
  // Packing (cost << kDisparityBits | d) makes one vectorised min give both the cost and its
  // d (ties go to the smaller disparity). Padding disparities (d >= n) are ORed to kNever.
  scratch.packed_index.resize(static_cast<size_t>(stride));
  for (int d = 0; d < stride; ++d) scratch.packed_index[d] = d < n ? static_cast<uint32_t>(d) : kNever;
  scratch.left_best.resize(static_cast<size_t>(width));
  const bool lr = options.left_right_check;
  // One entry per right pixel in reversed order (index width - 1 - x_right), plus `stride`
  // spare entries that absorb the impossible d > x of the left border.
  if (lr) scratch.right_best.assign(static_cast<size_t>(width + stride), kNever);
  const uint32_t* __restrict index = scratch.packed_index.data();
  uint32_t* __restrict right_best = scratch.right_best.data();

  if (lr) {
    // Best disparity of every right pixel: right pixel x - d sees left pixel x at disparity d.
    // Consecutive left pixels update windows of right_best shifted by one entry, which would
    // stall every load on the previous store; visiting x in steps of 16 shifts the windows by
    // whole 16-entry blocks instead, so each load meets a store of exactly its own block.
    for (int phase = 0; phase < 16; ++phase) {
      for (int x = std::max(phase, n - 1 + ((phase - (n - 1)) % 16 + 16) % 16); x < width; x += 16) {
        const uint16_t* __restrict a = agg + static_cast<size_t>(x) * stride;
        uint32_t* __restrict rb = right_best + (width - 1 - x);  // rb[d] = right pixel x - d
        for (int d0 = 0; d0 < stride; d0 += 16) {
          for (int k = 0; k < 16; ++k) {
            const uint32_t packed = (static_cast<uint32_t>(a[d0 + k]) << kDisparityBits) | index[d0 + k];
            rb[d0 + k] = std::min(rb[d0 + k], packed);
          }
        }
      }
    }
    // Left border (x < n - 1): only d <= x has a right pixel.
    for (int x = 0; x < std::min(n - 1, width); ++x) {
      const uint16_t* a = agg + static_cast<size_t>(x) * stride;
      for (int d = 0; d <= x; ++d) {
        uint32_t& r = right_best[width - 1 - x + d];
        r = std::min(r, (static_cast<uint32_t>(a[d]) << kDisparityBits) | static_cast<uint32_t>(d));
      }
    }
  }

  for (int x = 0; x < width; ++x) {
    const uint16_t* __restrict a = agg + static_cast<size_t>(x) * stride;
    uint32_t best = kNever;
    if (x + 1 >= n) {
      // All disparities have a right pixel: fixed-size blocks the compiler unrolls.
      uint32_t lane[16];
      for (int k = 0; k < 16; ++k) lane[k] = kNever;
      for (int d0 = 0; d0 < stride; d0 += 16) {
        for (int k = 0; k < 16; ++k) {
          const uint32_t packed = (static_cast<uint32_t>(a[d0 + k]) << kDisparityBits) | index[d0 + k];
          lane[k] = std::min(lane[k], packed);
        }
      }
      for (int k = 0; k < 16; ++k) best = std::min(best, lane[k]);
    } else {
      // Left border: only d <= x has a right pixel.
      for (int d = 0; d <= x; ++d) {
        best = std::min(best, (static_cast<uint32_t>(a[d]) << kDisparityBits) | static_cast<uint32_t>(d));
      }
    }
    const int d0 = static_cast<int>(best & (kMaxDisparities - 1));
    const int valid = std::min(x + 1, n);
    scratch.left_best[x] = static_cast<uint16_t>(d0);

    float disparity = static_cast<float>(d0);
    if (options.uniqueness_ratio > 0.0) {
      uint32_t second = kNever;
      for (int d = 0; d < valid; ++d) {
        if (d < d0 - 1 || d > d0 + 1) second = std::min<uint32_t>(second, a[d]);
      }
      const double best_cost = static_cast<double>(best >> kDisparityBits);
      if (second != kNever && best_cost > (1.0 - options.uniqueness_ratio) * static_cast<double>(second)) {
        disparity = kInvalid;
      }
    }
    if (options.subpixel != SubpixelFit::kNone && d0 > 0 && d0 + 1 < valid && std::isfinite(disparity)) {
      if (local_vertical == nullptr) {
        disparity += SubpixelOffset(options.subpixel, a[d0 - 1], a[d0], a[d0 + 1]);
      } else {
        float c[3] = {0.0f, 0.0f, 0.0f};
        for (int i = -local_radius; i <= local_radius; ++i) {
          const uint16_t* v = local_vertical + static_cast<size_t>(std::clamp(x + i, 0, width - 1)) * stride;
          c[0] += v[d0 - 1];
          c[1] += v[d0];
          c[2] += v[d0 + 1];
        }
        disparity += SubpixelOffset(options.subpixel, c[0], c[1], c[2]);
      }
    }
    disparity_row[x] = disparity;
  }

  if (lr) {
    for (int x = 0; x < width; ++x) {
      const int d0 = scratch.left_best[x];
      const int dr = static_cast<int>(right_best[width - 1 - (x - d0)] & (kMaxDisparities - 1));
      if (std::abs(dr - d0) > options.left_right_tolerance) disparity_row[x] = kInvalid;
    }
  }
}

}  // namespace anthesis::vision::internal
