// Semi-global aggregation (Hirschmueller 2008) of census Hamming costs along 4 or 8 paths.
// Two passes: the forward one (paths from the left and from above) and the backward one
// (from the right and from below). With two workers they run at the same time from opposite
// ends, each storing its half of the aggregated volume, and then finish the other half on the
// fly, so no worker ever waits for the other inside a phase.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "vision/census.h"
#include "vision/internal/stereo_kernels.h"

namespace anthesis::vision::internal {

struct SgmParams {
  int num_disparities = 64;
  int paths = 8;  // 4 or 8
  int p1 = 7;
  int p2 = 100;
  // Intensity-adaptive P2: across an intensity step of g grey levels the penalty for a jump
  // drops to max(P1 + 1, P2 / (1 + g / scale)), since depth edges tend to be image edges.
  // 0 = constant P2. Needs `gray` (the left image, CV_8UC1 size of the census, continuous).
  int p2_intensity_scale = 0;
  const uint8_t* gray = nullptr;
  int local_radius = 2;  // radius of the box of local costs handed to finish_row (-1 = none)
  int threads = 2;
  bool portable = false;  // force the portable loops (tests compare them with the AVX-512 ones)
};

// Path costs of one row: per pixel a padded vector of path costs (entries offset-1 and
// offset+n.. hold "infinity") and its minimum.
struct SgmPathRow {
  int lstride = 0;
  int offset = 0;
  std::vector<int16_t> values;
  std::vector<int16_t> minima;
};

// What one pass keeps between rows.
struct SgmPassBuffers {
  std::vector<uint8_t> costs;  // the cost rows of the rows this pass stores (SgmAggregate)
  std::vector<int16_t> zero;
  // Vector kernels: the paths from the previous row (vertical, from x - 1, from x + 1)
  // interleaved per pixel, one pixel's three vectors side by side, and their minima (4 entries
  // per pixel); the current row's grey steps per path and the P2 they give (4 per pixel).
  SgmPathRow across[2];
  std::vector<int16_t> step_index;
  std::vector<int16_t> step_p2;
  SgmPathRow horizontal[2];
  SgmPathRow vertical[2];
  SgmPathRow diagonal_minus[2];
  SgmPathRow diagonal_plus[2];
};

// Memory of one SGM run, kept by the caller so repeated runs allocate nothing.
struct SgmWorkspace {
  SgmPassBuffers forward;
  SgmPassBuffers backward;
  std::vector<uint16_t> stored;   // per row, the sums of the pass that reached it first
  std::vector<uint16_t> sums[2];  // one row per worker
  std::vector<uint16_t> local[2];  // per worker: column sums of the local costs (finishing phase)
};

// Called once per row with the summed path costs sums[x * CostStride(n) + d] and, when
// params.local_radius >= 0, the column sums of the raw costs over rows y - r .. y + r (same
// layout); `worker` is 0 or 1, for per-worker scratch.
using SgmRowCallback =
    std::function<void(int y, const uint16_t* sums, const uint16_t* local_vertical, int worker)>;

// Aggregates the costs of left vs right (right_reversed: each row of the right census reversed).
void SgmAggregate(const CensusImage& left, const std::vector<uint64_t>& right_reversed,
                  const SgmParams& params, SgmWorkspace& workspace, const SgmRowCallback& finish_row);

}  // namespace anthesis::vision::internal
