// SGM aggregation: the vector path steps (AVX2 or AVX-512, as the build has them) against the
// portable recurrence, over the cases the vector kernels treat apart: image widths of 1-3 pixels
// (the diagonals' predecessors outside the image on both sides at once), heights of 1-3 rows
// (one or two workers), disparity counts that are and are not a multiple of the register's
// lanes (the infinity tail), 1 to 20 blocks, the intensity-adaptive P2 (per-pixel penalties)
// and a constant one, 4 and 8 paths, and the local-cost column sums handed to each row.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vision/census.h"
#include "vision/internal/sgm.h"
#include "vision/internal/stereo_kernels.h"

namespace anthesis::vision::internal {
namespace {

struct SgmRun {
  std::vector<std::vector<uint16_t>> sums;   // per row: x-major, n entries per pixel
  std::vector<std::vector<uint16_t>> local;  // per row: the local column sums, same layout
};

struct Scene {
  cv::Mat left_grey;
  CensusImage left;
  std::vector<uint64_t> right_reversed;
};

Scene MakeScene(int width, int height, uint64_t seed) {
  cv::Mat left(height, width, CV_8UC1);
  cv::Mat right(height, width, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(left, cv::RNG::UNIFORM, 0, 256);
  rng.fill(right, cv::RNG::UNIFORM, 0, 256);
  // A few flat patches, so that the grey steps (and P2) take their whole range, 0 included.
  left(cv::Rect(0, 0, (width + 1) / 2, (height + 1) / 2)).setTo(cv::Scalar(90));
  Scene s;
  s.left_grey = left;
  s.left = *CensusTransform(left, {5, 3, 1});
  const CensusImage cr = *CensusTransform(right, {5, 3, 1});
  s.right_reversed.resize(cr.bits.size());
  for (int y = 0; y < cr.height; ++y) {
    for (int x = 0; x < cr.width; ++x) s.right_reversed[static_cast<size_t>(y) * cr.width + x] = cr.At(cr.width - 1 - x, y);
  }
  return s;
}

SgmRun Aggregate(const Scene& scene, SgmParams params, bool portable) {
  params.portable = portable;
  SgmWorkspace ws;
  const int w = scene.left.width;
  const int n = params.num_disparities;
  const int stride = CostStride(n);
  SgmRun run;
  run.sums.resize(static_cast<size_t>(scene.left.height));
  run.local.resize(static_cast<size_t>(scene.left.height));
  SgmAggregate(scene.left, scene.right_reversed, params, ws,
               [&](int y, const uint16_t* sums, const uint16_t* local, int) {
                 for (int x = 0; x < w; ++x) {
                   for (int d = 0; d < n; ++d) {
                     run.sums[static_cast<size_t>(y)].push_back(sums[x * stride + d]);
                     if (local != nullptr) run.local[static_cast<size_t>(y)].push_back(local[x * stride + d]);
                   }
                 }
               });
  return run;
}

TEST(Sgm, VectorPathStepsMatchThePortableRecurrence) {
  int cases = 0;
  for (const auto& [width, height] : {std::pair{1, 5}, std::pair{2, 3}, std::pair{3, 1}, std::pair{3, 2},
                                      std::pair{19, 7}, std::pair{40, 6}}) {
    const Scene scene = MakeScene(width, height, 100 + width * 7 + height);
    for (int n : {1, 5, 15, 16, 17, 31, 32, 40, 48, 63, 64, 65, 100, 270, 320}) {
      for (int paths : {4, 8}) {
        for (int threads : {1, 2}) {
          for (int scale : {0, 8, 1}) {
            SgmParams params;
            params.num_disparities = n;
            params.paths = paths;
            params.threads = threads;
            params.p1 = 11;
            params.p2 = scale == 1 ? 1000 : 97;  // 1000: P2 + min near the 16-bit lanes' headroom
            params.p2_intensity_scale = scale;
            params.gray = scale > 0 ? scene.left_grey.ptr<uint8_t>(0) : nullptr;
            params.local_radius = (n + width) % 3 - 1;  // -1 (none), 0 or 1
            const std::string where = "w " + std::to_string(width) + " h " + std::to_string(height) + " n " +
                                      std::to_string(n) + " paths " + std::to_string(paths) + " threads " +
                                      std::to_string(threads) + " P2 scale " + std::to_string(scale);
            const SgmRun fast = Aggregate(scene, params, false);
            const SgmRun portable = Aggregate(scene, params, true);
            ASSERT_EQ(fast.sums.size(), static_cast<size_t>(height)) << where;
            for (int y = 0; y < height; ++y) {
              ASSERT_EQ(fast.sums[y].size(), static_cast<size_t>(width) * n) << where << " y " << y;
              ASSERT_EQ(fast.sums[y], portable.sums[y]) << where << " y " << y;
              ASSERT_EQ(fast.local[y], portable.local[y]) << where << " y " << y;
            }
            ++cases;
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 6 * 15 * 2 * 2 * 3);
}

// The recurrence itself on a tiny case worked by hand: one row of two pixels, two disparities,
// 4 paths (along the row and vertical; one row, so the vertical path is the raw cost), one worker.
TEST(Sgm, SumsOfATinyRowFollowTheRecurrence) {
  cv::Mat grey(1, 2, CV_8UC1, cv::Scalar(0));
  CensusImage left;
  left.width = 2;
  left.height = 1;
  left.bit_count = 8;
  left.bits = {0x0Full, 0xF0ull};
  // right_reversed: index w - 1 - xr holds right pixel xr, so right(0) = 0x0F, right(1) = 0xFF.
  const std::vector<uint64_t> right_reversed = {0xFFull, 0x0Full};
  for (bool portable : {false, true}) {
    SgmParams params;
    params.num_disparities = 2;
    params.paths = 4;
    params.p1 = 1;
    params.p2 = 3;
    params.threads = 1;
    params.local_radius = -1;
    params.portable = portable;
    SgmWorkspace ws;
    std::vector<uint16_t> row;
    SgmAggregate(left, right_reversed, params, ws, [&](int, const uint16_t* s, const uint16_t*, int) {
      const int stride = CostStride(2);
      row = {s[0], s[1], s[stride], s[stride + 1]};
    });
    // Costs C(x, d) = popcount(left(x) ^ right(x - d)), the invalid cost (bit_count 8) where
    // x - d < 0: C(0, .) = (0, 8) (0x0F vs 0x0F; invalid), C(1, .) = (4, 8) (0xF0 vs 0xFF, 0x0F).
    // Left to right: L(0) = C(0) = (0, 8), min 0; L(1): d 0: 4 + min(0, 8 + 1, 0 + 3) - 0 = 4,
    // d 1: 8 + min(8, 0 + 1, 3) - 0 = 9. Right to left: L(1) = C(1) = (4, 8), min 4; L(0):
    // d 0: 0 + min(4, 8 + 1, 4 + 3) - 4 = 0, d 1: 8 + min(8, 4 + 1, 7) - 4 = 9. One row: the
    // vertical paths (down and up) are the raw costs. x = 0: (0, 8) + (0, 9) + 2 (0, 8) = (0, 33);
    // x = 1: (4, 9) + (4, 8) + 2 (4, 8) = (16, 33).
    EXPECT_EQ(row, (std::vector<uint16_t>{0, 33, 16, 33})) << (portable ? "portable" : "vector");
  }
}

}  // namespace
}  // namespace anthesis::vision::internal
