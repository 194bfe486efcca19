// The hand-vectorised kernels against their portable versions on random costs (AVX-512 or AVX2
// kernels as the build has them; with neither, both calls take the portable path).
#include "vision/internal/stereo_kernels.h"

#include "vision/internal/sgm.h"

#include <bit>
#include <limits>
#include <random>
#include <string>
#include <algorithm>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace anthesis::vision::internal {
namespace {

TEST(StereoKernels, VectorisedWinnersMatchThePortableOnes) {
  std::mt19937 rng(7);
  for (int n : {1, 5, 16, 17, 31, 32, 33, 64, 100, 128, 200}) {
    const int width = 300;
    const int stride = CostStride(n);
    std::vector<uint16_t> agg(static_cast<size_t>(width) * stride);
    // Few distinct values so ties are common; padding entries get small values that must be
    // ignored.
    std::uniform_int_distribution<int> value(0, 12);
    for (int x = 0; x < width; ++x) {
      for (int d = 0; d < stride; ++d) agg[x * stride + d] = static_cast<uint16_t>(d < n ? 3 + value(rng) : 0);
    }
    std::vector<uint16_t> left_fast(width);
    std::vector<uint16_t> left_portable(width);
    LeftWinners(agg.data(), width, stride, n, true, left_fast.data());
    LeftWinners(agg.data(), width, stride, n, false, left_portable.data());
    EXPECT_EQ(left_fast, left_portable) << "n " << n;
    for (int x = 0; x < width; ++x) {
      ASSERT_LT(left_fast[x], std::min(x + 1, n)) << "n " << n << " x " << x;
    }

    std::vector<uint32_t> right_fast(width + stride, std::numeric_limits<uint32_t>::max());
    std::vector<uint32_t> right_portable = right_fast;
    RightWinners(agg.data(), width, stride, n, true, right_fast.data());
    RightWinners(agg.data(), width, stride, n, false, right_portable.data());
    for (int i = 0; i < width; ++i) ASSERT_EQ(right_fast[i], right_portable[i]) << "n " << n << " i " << i;
    // And against the definition: right pixel xr's best over left pixels xr + d.
    for (int xr = 0; xr < width; ++xr) {
      uint32_t best = std::numeric_limits<uint32_t>::max();
      for (int d = 0; d < n && xr + d < width; ++d) {
        best = std::min(best, static_cast<uint32_t>(agg[(xr + d) * stride + d]) << kDisparityBits | d);
      }
      ASSERT_EQ(right_fast[width - 1 - xr], best) << "n " << n << " xr " << xr;
    }
  }
}

TEST(StereoKernels, FusedBoxAndWinnersMatchTheSeparatePassesAndTheDefinition) {
  std::mt19937 rng(5);
  for (int n : {1, 5, 16, 17, 32, 33, 48, 64, 69, 100, 127, 128, 134, 200, 256}) {
    for (int width : {1, 3, 16, 17, 40, 300}) {
      for (int radius : {0, 1, 2, 3}) {
        const int stride = CostStride(n);
        std::vector<uint16_t> vertical(static_cast<size_t>(width) * stride);
        // Few distinct values so ties are common; padding entries get small values that must
        // be ignored.
        std::uniform_int_distribution<int> value(0, 9);
        for (int x = 0; x < width; ++x) {
          for (int d = 0; d < stride; ++d) vertical[x * stride + d] = static_cast<uint16_t>(d < n ? 2 + value(rng) : 0);
        }
        const size_t row = static_cast<size_t>(width) * stride;
        std::vector<uint16_t> box_fast(row);
        std::vector<uint16_t> box_portable(row);
        std::vector<uint16_t> left_fast(width);
        std::vector<uint16_t> left_portable(width);
        std::vector<uint32_t> right_fast(width + stride, 7);
        std::vector<uint32_t> right_portable(width + stride, 7);
        BoxAndWinners(vertical.data(), width, stride, n, radius, true, true, box_fast.data(), left_fast.data(),
                      right_fast.data());
        BoxAndWinners(vertical.data(), width, stride, n, radius, true, false, box_portable.data(), left_portable.data(),
                      right_portable.data());
        const std::string where = "n " + std::to_string(n) + " width " + std::to_string(width) + " r " +
                                  std::to_string(radius);
        for (int x = 0; x < width; ++x) {
          for (int d = 0; d < n; ++d) {
            int expected = 0;
            for (int k = -radius; k <= radius; ++k) expected += vertical[std::clamp(x + k, 0, width - 1) * stride + d];
            ASSERT_EQ(box_fast[x * stride + d], expected) << where << " x " << x << " d " << d;
            ASSERT_EQ(box_portable[x * stride + d], expected) << where << " x " << x << " d " << d;
          }
        }
        ASSERT_EQ(left_fast, left_portable) << where;
        // Without the left-right check: the same box and left winners, right winners untouched.
        std::vector<uint16_t> box_alone(row);
        std::vector<uint16_t> left_alone(width);
        std::vector<uint32_t> right_alone(width + stride, 7);
        BoxAndWinners(vertical.data(), width, stride, n, radius, false, true, box_alone.data(), left_alone.data(),
                      right_alone.data());
        ASSERT_EQ(box_alone, box_fast) << where;
        ASSERT_EQ(left_alone, left_fast) << where;
        ASSERT_EQ(right_alone, std::vector<uint32_t>(width + stride, 7)) << where;
        for (int x = 0; x < width; ++x) {
          uint32_t best = std::numeric_limits<uint32_t>::max();
          for (int d = 0; d < std::min(x + 1, n); ++d) {
            best = std::min(best, static_cast<uint32_t>(box_fast[x * stride + d]) << kDisparityBits | d);
          }
          ASSERT_EQ(left_fast[x], best & (kMaxDisparities - 1)) << where << " x " << x;
        }
        for (int xr = 0; xr < width; ++xr) {
          uint32_t best = std::numeric_limits<uint32_t>::max();
          for (int d = 0; d < n && xr + d < width; ++d) {
            best = std::min(best, static_cast<uint32_t>(box_fast[(xr + d) * stride + d]) << kDisparityBits | d);
          }
          // The fused pass's entries: the disparity, and the cost or 0 above it (AVX2).
          const uint32_t fast = right_fast[width - 1 - xr];
          ASSERT_EQ(fast & (kMaxDisparities - 1), best & (kMaxDisparities - 1)) << where << " xr " << xr;
          ASSERT_TRUE(fast >> kDisparityBits == 0 || fast == best) << where << " xr " << xr;
          ASSERT_EQ(right_portable[width - 1 - xr], best) << where << " xr " << xr;
        }
      }
    }
  }
}

TEST(StereoKernels, VectorisedHammingCostsMatchThePortableOnesAndTheDefinition) {
  std::mt19937_64 rng(11);
  // n: below, at and above the 16- and 32-lane blocks (strides of 16 to 272, whole blocks plus
  // a 16-lane tail); widths: narrower than n (all left border), around the blocks, and one
  // beyond the AVX2 kernel's fixed plane stride (1024 + padding).
  // (32, 64, 96 and 128: the kernel's whole-block row; widths 300 and 1100 reach past its
  // left border for all of them.)
  for (int n : {1, 7, 8, 9, 16, 17, 31, 32, 33, 40, 48, 63, 64, 65, 96, 100, 128, 129, 270}) {
    for (int width : {1, 5, 31, 33, 64, 101, 300, 1100}) {
      if (width == 1100 && n != 64 && n != 17 && n != 128) continue;  // the wide row for three strides only
      const int stride = CostStride(n);
      std::vector<uint64_t> left(width);
      std::vector<uint64_t> right(width);
      for (int x = 0; x < width; ++x) {
        // 62-bit descriptors, as the 9x7 census makes, and every fourth pair with all 64 bits
        // (the top nibble plane).
        const int shift = x % 4 == 0 ? 0 : 2;
        left[x] = rng() >> shift;
        right[x] = rng() >> shift;
      }
      std::vector<uint64_t> right_reversed(right.rbegin(), right.rend());
      // Padding entries beyond n must be left alone by both.
      std::vector<uint8_t> fast(static_cast<size_t>(width) * stride, 0xAB);
      std::vector<uint8_t> portable = fast;
      HammingCostRow(left.data(), right_reversed.data(), width, n, stride, 63, fast.data(), true);
      HammingCostRow(left.data(), right_reversed.data(), width, n, stride, 63, portable.data(), false);
      ASSERT_EQ(fast, portable) << "n " << n << " width " << width;
      for (int x = 0; x < width; ++x) {
        for (int d = 0; d < n; ++d) {
          const int expected = d <= x ? std::popcount(left[x] ^ right[x - d]) : 63;
          ASSERT_EQ(fast[x * stride + d], expected) << "n " << n << " x " << x << " d " << d;
        }
        for (int d = n; d < stride; ++d) ASSERT_EQ(fast[x * stride + d], 0xAB);
      }
      // The sliding-window update: the next row replaces this one and the sums follow.
      std::vector<uint64_t> next_left(width);
      for (size_t x = 0; x < next_left.size(); ++x) next_left[x] = rng() >> (x % 4 == 1 ? 0 : 2);
      std::vector<uint16_t> vertical(fast.size());
      for (size_t i = 0; i < vertical.size(); ++i) vertical[i] = static_cast<uint16_t>(500 + fast[i]);
      std::vector<uint16_t> vertical_portable = vertical;
      HammingCostRowUpdate(next_left.data(), right_reversed.data(), width, n, stride, 63, fast.data(), vertical.data(), true);
      HammingCostRowUpdate(next_left.data(), right_reversed.data(), width, n, stride, 63, portable.data(),
                           vertical_portable.data(), false);
      std::vector<uint8_t> fresh(fast.size(), 0xAB);
      HammingCostRow(next_left.data(), right_reversed.data(), width, n, stride, 63, fresh.data(), false);
      ASSERT_EQ(fast, fresh) << "n " << n << " width " << width;
      for (int x = 0; x < width; ++x) {
        for (int d = 0; d < n; ++d) {
          const size_t i = static_cast<size_t>(x) * stride + d;
          ASSERT_EQ(vertical[i], 500 + fresh[i]) << "n " << n << " x " << x << " d " << d;
          ASSERT_EQ(vertical_portable[i], 500 + fresh[i]);
        }
      }
    }
  }
}

TEST(StereoKernels, SubpixelFitMatchesItsDefinition) {
  // SelectDisparityRow's fit (vectorised eight pixels at a time where the build has AVX2, the
  // rest scalar) against the formulas, exactly: winner d0 (first minimum), c-, c0, c+ around
  // it, offset 0.5 (c- - c+) / denominator clamped to [-0.5, 0.5], 0 where the denominator is
  // not positive or d0 is at an end of its range.
  std::mt19937 rng(17);
  for (SubpixelFit fit : {SubpixelFit::kParabola, SubpixelFit::kEquiangular}) {
    for (int n : {3, 16, 64}) {
      for (int width : {5, 37, 300}) {
        const int stride = CostStride(n);
        std::vector<uint16_t> agg(static_cast<size_t>(width) * stride, 0);
        std::uniform_int_distribution<int> value(0, 40);
        for (int x = 0; x < width; ++x) {
          for (int d = 0; d < n; ++d) agg[x * stride + d] = static_cast<uint16_t>(100 + value(rng));
        }
        // The fit on agg itself, and (SGM's) on box sums of local costs over 1 and 5 columns.
        std::vector<uint16_t> local(agg.size());
        std::uniform_int_distribution<int> local_value(0, 2000);
        for (auto& v : local) v = static_cast<uint16_t>(local_value(rng));
        for (int local_radius : {-1, 0, 2}) {
          WinnerOptions options;
          options.num_disparities = n;
          options.subpixel = fit;
          options.left_right_check = false;
          WinnerScratch scratch;
          std::vector<float> row(width);
          SelectDisparityRow(agg.data(), width, stride, options, scratch, row.data(),
                             local_radius < 0 ? nullptr : local.data(), std::max(local_radius, 0));
          for (int x = 0; x < width; ++x) {
            const uint16_t* a = agg.data() + x * stride;
            const int valid = std::min(x + 1, n);
            int d0 = 0;
            for (int d = 1; d < valid; ++d) d0 = a[d] < a[d0] ? d : d0;
            float expected = static_cast<float>(d0);
            if (d0 > 0 && d0 + 1 < valid) {
              float cm = a[d0 - 1];
              float c0 = a[d0];
              float cp = a[d0 + 1];
              if (local_radius >= 0) {
                cm = c0 = cp = 0.0f;
                for (int i = -local_radius; i <= local_radius; ++i) {
                  const uint16_t* v = local.data() + std::clamp(x + i, 0, width - 1) * stride;
                  cm += v[d0 - 1];
                  c0 += v[d0];
                  cp += v[d0 + 1];
                }
              }
              const float denominator = fit == SubpixelFit::kParabola ? cm - 2.0f * c0 + cp : std::max(cm, cp) - c0;
              if (denominator > 0.0f) expected += std::clamp(0.5f * (cm - cp) / denominator, -0.5f, 0.5f);
            }
            ASSERT_EQ(row[x], expected) << "fit " << static_cast<int>(fit) << " n " << n << " width " << width
                                        << " local radius " << local_radius << " x " << x;
          }
        }
      }
    }
  }
}

TEST(StereoKernels, MedianMatchesOpenCvIncludingInvalidPixels) {
  cv::Mat d(53, 71, CV_32FC1);
  cv::RNG rng(13);
  rng.fill(d, cv::RNG::UNIFORM, 0.0f, 40.0f);
  for (int i = 0; i < 600; ++i) d.at<float>(rng.uniform(0, 53), rng.uniform(0, 71)) = std::numeric_limits<float>::infinity();
  cv::Mat ours;
  cv::Mat theirs;
  Median3x3(d, ours);
  cv::medianBlur(d, theirs, 3);
  EXPECT_EQ(cv::countNonZero(ours != theirs), 0);
}

TEST(StereoKernels, VectorisedSgmMatchesThePortableLoops) {
  cv::Mat left(29, 300, CV_8UC1);
  cv::Mat right(29, 300, CV_8UC1);
  cv::RNG rng(9);
  rng.fill(left, cv::RNG::UNIFORM, 0, 256);
  rng.fill(right, cv::RNG::UNIFORM, 0, 256);
  const CensusImage cl = *CensusTransform(left, {7, 5, 1});
  const CensusImage cr = *CensusTransform(right, {7, 5, 1});
  std::vector<uint64_t> reversed(cr.bits.size());
  for (int y = 0; y < cr.height; ++y) {
    for (int x = 0; x < cr.width; ++x) reversed[y * cr.width + x] = cr.At(cr.width - 1 - x, y);
  }
  for (int n : {5, 9, 16, 17, 32, 45, 64, 150, 256, 257, 300}) {
    for (int paths : {4, 8}) {
      for (int threads : {1, 2}) {
        std::vector<std::vector<uint16_t>> sums[2];
        for (int variant = 0; variant < 2; ++variant) {
          SgmParams params;
          params.num_disparities = n;
          params.paths = paths;
          params.threads = threads;
          params.portable = variant == 1;
          SgmWorkspace ws;
          sums[variant].resize(cl.height);
          const int stride = CostStride(n);
          SgmAggregate(cl, reversed, params, ws, [&](int y, const uint16_t* s, const uint16_t*, int) {
            for (int x = 0; x < cl.width; ++x) {
              for (int d = 0; d < n; ++d) sums[variant][y].push_back(s[x * stride + d]);
            }
          });
        }
        EXPECT_EQ(sums[0], sums[1]) << "n " << n << " paths " << paths << " threads " << threads;
      }
    }
  }
}

}  // namespace
}  // namespace anthesis::vision::internal
