// Hot loops shared by the census and SGM disparity modes: rows of Hamming costs, a sliding
// vertical window of them, and the winner-takes-all of one row of aggregated costs (subpixel,
// uniqueness, left-right check). Cost rows are laid out [x][d] with a per-pixel stride that is
// a multiple of 16 and >= the number of disparities, so the compiler vectorises over d.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "vision/census.h"
#include "vision/disparity.h"

namespace anthesis::vision::internal {

// Costs and disparities are packed as (cost << kDisparityBits | d) so one vectorised min finds
// both; this bounds the number of disparities.
inline constexpr int kDisparityBits = 10;
inline constexpr int kMaxDisparities = 1 << kDisparityBits;

inline int RoundUp(int value, int multiple) { return (value + multiple - 1) / multiple * multiple; }

// AVX-512 kernels (hand-written where the compiler's vectorisation was 3-4x slower) when the
// build targets a CPU with AVX-512BW; portable loops otherwise. Cost rows are padded to the
// vector width in 16-bit lanes.
#if defined(__AVX512F__) && defined(__AVX512BW__)
inline constexpr bool kHaveAvx512 = true;
inline constexpr int kCostLanes = 32;
#else
inline constexpr bool kHaveAvx512 = false;
inline constexpr int kCostLanes = 16;
#endif

// Entries per pixel in cost rows. Up to 16 disparities take 16 entries (the vector kernels
// then use 256-bit registers) rather than half-empty rows of 32.
inline int CostStride(int num_disparities) { return RoundUp(num_disparities, num_disparities <= 16 ? 16 : kCostLanes); }

// CensusInto in two steps, for callers that split the rows themselves: CensusPrepare pads the
// image and sizes `result`; CensusRows then fills descriptor rows [y_begin, y_end) (any split
// gives the same descriptors).
void CensusPrepare(const cv::Mat& gray, const CensusOptions& options, cv::Mat& padded, CensusImage& result);
void CensusRows(const cv::Mat& padded, const CensusOptions& options, CensusImage& result, int y_begin, int y_end);
// Census transform into `result` (its memory reused), with `padded` as scratch. Inputs are
// already validated.
void CensusInto(const cv::Mat& gray, const CensusOptions& options, cv::Mat& padded, CensusImage& result);
// CensusRows writing descriptor row y (y_begin <= y < y_end, rows of the image `padded` was
// padded from) to out + (y - y_begin) * width, for callers that keep rows in their own memory;
// `reversed`: each row reversed (column x's descriptor at width - 1 - x), as the cost rows read
// the right image's.
void CensusRowsInto(const cv::Mat& padded, const CensusOptions& options, int width, int y_begin, int y_end,
                    uint64_t* out, bool reversed = false);

// costs[x * stride + d] = Hamming(left[x], right[x - d]) for d <= x, `invalid_cost` for d > x
// (no right pixel), d in [0, num_disparities). `right_reversed[i]` = right[width - 1 - i], so
// the right descriptors for increasing d are contiguous. `vectorised`: the AVX-512 kernel when
// the build has it (the same values; false forces the portable loop, for tests).
void HammingCostRow(const uint64_t* left, const uint64_t* right_reversed, int width,
                    int num_disparities, int stride, uint8_t invalid_cost, uint8_t* costs, bool vectorised = true);
// The same replacing the previous row in `costs` (a sliding window's leaving row) and adding
// new - old to `vertical` (the window's sums, same layout, entries < num_disparities).
void HammingCostRowUpdate(const uint64_t* left, const uint64_t* right_reversed, int width, int num_disparities,
                          int stride, uint8_t invalid_cost, uint8_t* costs, uint16_t* vertical, bool vectorised = true);

// The descriptor rows a cost window reads: image row y (0 <= y < height) of the left image at
// left + (y % ring_rows) * width and the same row of the right image, reversed, at the same
// offset from right_reversed. ring_rows = height for whole images; fewer for rings the caller
// refills ahead of the window (every row the window reads must be there when it reads it).
struct CensusRowSource {
  const uint64_t* left = nullptr;
  const uint64_t* right_reversed = nullptr;
  int width = 0;
  int height = 0;
  int ring_rows = 1;
  int bit_count = 0;

  const uint64_t* Left(int y) const { return left + static_cast<size_t>(y % ring_rows) * width; }
  const uint64_t* RightReversed(int y) const {
    return right_reversed + static_cast<size_t>(y % ring_rows) * width;
  }
};

// The Hamming cost rows y - r .. y + r (rows clamped to the image) and their sum, sliding up or
// down the image one row at a time. Memory is kept between uses.
class CostWindow {
 public:
  // Starts at row y of whole census images; `step` (+1 or -1) is the direction Advance() moves in.
  void Start(const CensusImage& left, const std::vector<uint64_t>& right_reversed, int num_disparities,
             int radius, int y, int step);
  // The same over any row source (`rows` is copied; the memory it points to is not).
  void Start(const CensusRowSource& rows, int num_disparities, int radius, int y, int step);
  void Advance();
  int y() const { return y_; }
  const uint8_t* Centre() const { return Slot(y_); }  // the costs of row y
  const uint16_t* Vertical() const { return vertical_.data(); }  // sum over the window

 private:
  uint8_t* Slot(int k) const;
  void Compute(int k);

  CensusRowSource rows_;
  int n_ = 0;
  int stride_ = 0;
  int radius_ = 0;
  int y_ = 0;
  int step_ = 1;
  uint8_t invalid_cost_ = 0;
  mutable std::vector<uint8_t> ring_;
  std::vector<uint16_t> vertical_;
};

// 3x3 median of a CV_32FC1 map with replicated borders (cv::medianBlur's result, which is
// not vectorised for floats and was the slowest step of the census mode). +inf sorts last.
void Median3x3(const cv::Mat& in, cv::Mat& out);
// The same for rows y_begin .. y_end - 1 of `out` (already allocated, not `in`), so the rows
// can be split between threads.
void Median3x3Rows(const cv::Mat& in, cv::Mat& out, int y_begin, int y_end);
// One row of it: the median of each pixel's 3x3 neighbourhood in rows `above`, `row` and
// `below` (the caller replicates rows at the borders; columns are replicated here), `width`
// floats each, written to `out` (none of the three).
void Median3x3Row(const float* above, const float* row, const float* below, int width, float* out);

// What the winner-takes-all keeps of the options.
struct WinnerOptions {
  int num_disparities = 64;
  SubpixelFit subpixel = SubpixelFit::kEquiangular;
  bool left_right_check = true;
  int left_right_tolerance = 1;
  double uniqueness_ratio = 0.0;
};

// Per-thread scratch for SelectDisparityRow.
struct WinnerScratch {
  std::vector<uint32_t> right_best;    // per right pixel, reversed: d in the low kDisparityBits bits (see BoxAndWinners)
  std::vector<uint16_t> left_best;     // integer disparity per left pixel
  std::vector<float> fit[3];           // costs at d - 1, d, d + 1 of each left pixel's winner
  std::vector<uint8_t> fit_ok;         // 1 where d - 1 and d + 1 exist
};

// Disparities of one row from aggregated costs agg[x * stride + d] (entries num_disparities ..
// stride - 1 are ignored): writes disparity_row[x] in px, +inf where invalid. The subpixel fit
// uses agg itself, or, when `local_vertical` is given, box sums of local costs over
// x - local_radius .. x + local_radius of those column sums (same layout as agg).
void SelectDisparityRow(const uint16_t* agg, int width, int stride, const WinnerOptions& options,
                        WinnerScratch& scratch, float* disparity_row,
                        const uint16_t* local_vertical = nullptr, int local_radius = 0);

// SelectDisparityRow of the horizontal box over x - radius .. x + radius (borders replicated)
// of the column sums `vertical` (the census mode's aggregation): the box row is written to
// `box` (width * stride entries). With AVX-512 and a stride of 32..256 the box, both winner
// searches and the right winners' window stay in registers in one pass over the row (the
// separate box, left-winner and right-winner passes were half of the census mode's time).
void BoxSelectDisparityRow(const uint16_t* vertical, int width, int stride, int radius, const WinnerOptions& options,
                           WinnerScratch& scratch, uint16_t* box, float* disparity_row);

// The box and winners of BoxSelectDisparityRow, fused (`vectorised`, when the build and the
// stride allow) or as the box followed by LeftWinners and RightWinners; exposed for tests.
// right_best: width + stride entries, the right winners of every right pixel (when
// `left_right`; untouched otherwise): the disparity in the low kDisparityBits bits (all the
// left-right check reads); above them the winner's cost in the separate passes and the AVX-512
// pass, 0 in the AVX2 pass (which saves extracting it per pixel).
void BoxAndWinners(const uint16_t* vertical, int width, int stride, int n, int radius, bool left_right,
                   bool vectorised, uint16_t* box, uint16_t* left_best, uint32_t* right_best);

// The two halves of SelectDisparityRow's search, in a portable and (when built with AVX-512)
// a vectorised version, exposed so tests can check they agree.
// left_best[x] = argmin over d < min(x + 1, n) of agg[x][d] (ties: the smaller d).
void LeftWinners(const uint16_t* agg, int width, int stride, int n, bool vectorised, uint16_t* left_best);
// right_best[width - 1 - xr] = min over d of (agg[xr + d][d] << kDisparityBits | d); needs
// width + stride entries, initialised to all ones.
void RightWinners(const uint16_t* agg, int width, int stride, int n, bool vectorised, uint32_t* right_best);

}  // namespace anthesis::vision::internal
