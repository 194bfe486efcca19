#include "vision/disparity.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <limits>
#include <string>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/census.h"
#include "vision/image_checks.h"
#include "vision/internal/census_local.h"
#include "vision/internal/parallel.h"
#include "vision/internal/sgm.h"
#include "vision/internal/stereo_kernels.h"

namespace anthesis::vision {

const char* DisparityMethodName(DisparityMethod method) {
  return method == DisparityMethod::kCensus ? "census" : "sgm";
}

Expected<DisparityMethod> ParseDisparityMethod(const std::string& name) {
  if (name == "census") return DisparityMethod::kCensus;
  if (name == "sgm") return DisparityMethod::kSgm;
  return MakeError(ErrorCode::kInvalidArgument, "unknown disparity method '" + name + "' (use census or sgm)");
}

const char* SubpixelFitName(SubpixelFit fit) {
  switch (fit) {
    case SubpixelFit::kNone: return "none";
    case SubpixelFit::kParabola: return "parabola";
    case SubpixelFit::kEquiangular: return "equiangular";
  }
  return "none";
}

Expected<SubpixelFit> ParseSubpixelFit(const std::string& name) {
  if (name == "none") return SubpixelFit::kNone;
  if (name == "parabola") return SubpixelFit::kParabola;
  if (name == "equiangular") return SubpixelFit::kEquiangular;
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown subpixel fit '" + name + "' (use none, parabola or equiangular)");
}

DisparityOptions DisparityOptions::PaperCensus(int max_disparity) {
  DisparityOptions o;
  o.method = DisparityMethod::kCensus;
  o.max_disparity = max_disparity;
  o.aggregation_window = 1;
  o.subpixel = SubpixelFit::kNone;
  o.left_right_check = false;
  o.median_filter = false;
  return o;
}

Status DisparityOptions::Validate() const {
  auto bad = [](const std::string& m) -> Status { return MakeError(ErrorCode::kInvalidArgument, m); };
  if (max_disparity < 1 || max_disparity >= internal::kMaxDisparities) {
    return bad("max disparity must be in 1.." + std::to_string(internal::kMaxDisparities - 1) + " (got " +
               std::to_string(max_disparity) + ")");
  }
  if (min_disparity < 0 || min_disparity >= max_disparity) {
    return bad("min disparity must be in 0..max disparity - 1 (got " + std::to_string(min_disparity) + ")");
  }
  ANTHESIS_RETURN_IF_ERROR((CensusOptions{census_width, census_height, threads}.Validate()));
  if (aggregation_window < 1 || aggregation_window > 15 || aggregation_window % 2 == 0) {
    return bad("aggregation window must be odd and in 1..15 (got " + std::to_string(aggregation_window) + ")");
  }
  if (left_right_tolerance < 0) return bad("left-right tolerance must be >= 0");
  if (!(uniqueness_ratio >= 0.0 && uniqueness_ratio < 1.0)) return bad("uniqueness ratio must be in [0, 1)");
  if (sgm_paths != 4 && sgm_paths != 8) {
    return bad("SGM paths must be 4 or 8 (got " + std::to_string(sgm_paths) + ")");
  }
  if (sgm_p2_intensity_scale < 0 || sgm_p2_intensity_scale > 255) {
    return bad("SGM P2 intensity scale must be in 0..255");
  }
  if (sgm_subpixel_window < 0 || sgm_subpixel_window > 15 ||
      (sgm_subpixel_window > 0 && sgm_subpixel_window % 2 == 0)) {
    return bad("SGM subpixel window must be 0 or odd in 1..15 (got " + std::to_string(sgm_subpixel_window) + ")");
  }
  if (sgm_run_in_px < 0 || sgm_run_in_px > 64) {
    return bad("SGM run-in must be in 0..64 px (got " + std::to_string(sgm_run_in_px) + ")");
  }
  if (sgm_p1 < 0 || sgm_p2 < sgm_p1 || sgm_p2 > 1000) {
    return bad("SGM penalties must satisfy 0 <= P1 <= P2 <= 1000 (got P1 " + std::to_string(sgm_p1) +
               ", P2 " + std::to_string(sgm_p2) + ")");
  }
  if (threads < 0) return bad("threads must be >= 0");
  return Status::Ok();
}

namespace {

// 1 for a finite value: the exponent bits not all set (as std::isfinite), branch-free so the
// counting loops vectorise.
inline uint32_t FiniteBit(float v) { return (std::bit_cast<uint32_t>(v) & 0x7F800000u) != 0x7F800000u ? 1u : 0u; }

// Finite entries of d[0 .. width - 1].
uint32_t FiniteCount(const float* d, int width) {
  uint32_t valid = 0;
  for (int x = 0; x < width; ++x) valid += FiniteBit(d[x]);
  return valid;
}

}  // namespace

void FillInvalidDisparity(cv::Mat& disparity) {
  const float invalid = std::numeric_limits<float>::infinity();
  for (int y = 0; y < disparity.rows; ++y) {
    float* row = disparity.ptr<float>(y);
    std::fill(row, row + disparity.cols, invalid);
  }
}

double DisparityDensity(const cv::Mat& disparity, const cv::Mat& mask) {
  if (disparity.empty() || disparity.type() != CV_32FC1) return 0.0;
  size_t valid = 0;
  size_t total = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(y);
    // Counted branch-free (this scan of the whole map was a serial part of a 2-core disparity).
    uint32_t row_valid = 0;
    if (m == nullptr) {
      row_valid = FiniteCount(d, disparity.cols);
      total += static_cast<size_t>(disparity.cols);
    } else {
      uint32_t row_total = 0;
      for (int x = 0; x < disparity.cols; ++x) {
        const uint32_t inside = m[x] != 0 ? 1u : 0u;
        row_total += inside;
        row_valid += inside & FiniteBit(d[x]);
      }
      total += row_total;
    }
    valid += row_valid;
  }
  return total == 0 ? 0.0 : static_cast<double>(valid) / static_cast<double>(total);
}

namespace {

// Rows per job of the SGM mode's short 2-core regions (census stage, median filter): many small
// jobs handed out one at a time, so a pool thread that wakes late still takes its share.
constexpr int kRowsPerJob = 32;

// Census rows the census mode makes at a time, ahead of the cost window that reads them (and
// rows it filters at a time behind it).
constexpr int kCensusRowsAhead = 8;

// Rows [y_begin, y_end) of `census` reversed into `reversed` (already sized).
void ReverseRows(const CensusImage& census, std::vector<uint64_t>& reversed, int y_begin, int y_end) {
  for (int y = y_begin; y < y_end; ++y) {
    const uint64_t* src = census.Row(y);
    uint64_t* dst = reversed.data() + static_cast<size_t>(y) * census.width;
    for (int x = 0; x < census.width; ++x) dst[x] = src[census.width - 1 - x];
  }
}

// Back from the shifted search to disparities of the full image: + min_disparity, and pixels
// whose match falls left of the right image (x_offset: the left crop's column) are invalid.
void ShiftRow(float* d, int width, int min_disparity, int x_offset) {
  if (min_disparity == 0 && x_offset == 0) {
    // The winners keep d <= x (their offsets are within 0.5 px): nothing falls off.
    return;
  }
  for (int x = 0; x < width; ++x) {
    if (!std::isfinite(d[x])) continue;
    d[x] += static_cast<float>(min_disparity);
    if (x_offset + x - d[x] < -0.5f) d[x] = std::numeric_limits<float>::infinity();
  }
}

internal::WinnerOptions WinnerFrom(const DisparityOptions& o, int num_disparities) {
  internal::WinnerOptions w;
  w.num_disparities = num_disparities;
  w.subpixel = o.subpixel;
  w.left_right_check = o.left_right_check;
  w.left_right_tolerance = o.left_right_tolerance;
  w.uniqueness_ratio = o.uniqueness_ratio;
  return w;
}

}  // namespace

namespace internal {

// Scratch of one sweep of the local method, all of it rings of the few rows in flight (so a
// sweep's memory stays in its core's cache: the whole-band census images were ~4 MB a band,
// written and read once per call): the grey rows of each census chunk with the census window's
// border, the descriptor rows between the census and the cost window, the cost window, and
// the raw disparity rows between the winners and the median.
struct LocalBandBuffers {
  cv::Mat padded_left;  // the grey rows of one census chunk of each image, with the border
  cv::Mat padded_right;
  std::vector<uint64_t> left_ring;            // descriptor rows of the left image, row y at y % ring rows
  std::vector<uint64_t> right_reversed_ring;  // those of the right image, each reversed
  CostWindow window;  // the cost rows inside the vertical window and their sums
  std::vector<uint16_t> box;
  WinnerScratch winner;
  cv::Mat raw;  // ring of the band's disparity rows before the median, row j at j % its rows
};

// All the memory one disparity computation needs, kept between calls.
struct DisparityWorkspace {
  cv::Mat gray_left;
  cv::Mat gray_right;
  cv::Mat padded;
  cv::Mat padded_right;
  CensusImage census_left;
  CensusImage census_right;
  std::vector<uint64_t> right_reversed;
  LocalBandBuffers bands[2];  // the census mode's two sweeps (top down, bottom up)
  SgmWorkspace sgm;
  WinnerScratch sgm_winner[2];
};

}  // namespace internal

namespace {

// Background filling along a row of w pixels: an invalid run takes the smaller of the disparities at its
// two ends (one end at the border); each end is the median of up to three valid pixels
// there, since the pixel right at an occlusion edge is often off. Rows with no valid pixel
// stay invalid.
void FillInvalidRow(float* d, int w) {
  const float inf = std::numeric_limits<float>::infinity();
  {
    auto end_value = [&](int from, int step) {
      float v[3];
      int n = 0;
      for (int x = from; x >= 0 && x < w && n < 3 && std::isfinite(d[x]); x += step) v[n++] = d[x];
      if (n == 0) return inf;
      if (n == 1) return v[0];
      if (n == 2) return std::min(v[0], v[1]);
      return std::max(std::min(v[0], v[1]), std::min(std::max(v[0], v[1]), v[2]));
    };
    int x = 0;
    while (x < w) {
      if (std::isfinite(d[x])) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < w && !std::isfinite(d[x])) ++x;
      const float fill = std::min(end_value(start - 1, -1), end_value(x, 1));
      if (std::isfinite(fill)) std::fill(d + start, d + x, fill);
    }
  }
}

// The same for every row of a map.
void FillInvalid(cv::Mat& disparity) {
  for (int y = 0; y < disparity.rows; ++y) FillInvalidRow(disparity.ptr<float>(y), disparity.cols);
}

// Rows [top, bottom) of the census mode's map not yet claimed by either of its two sweeps,
// packed into one word so a claim is one compare-and-swap.
class RowClaims {
 public:
  // `top_limit`: the top sweep claims only rows above it (tests; `rows` = no limit).
  RowClaims(int rows, int top_limit) : free_(Pack(0, rows)), top_limit_(top_limit) {}

  // Claims up to `count` rows from the top (`down`) or the bottom: [begin, end). False when
  // none are left.
  bool Claim(bool down, int count, int& begin, int& end) {
    uint64_t now = free_.load(std::memory_order_relaxed);
    for (;;) {
      const int top = static_cast<int>(now >> 32);
      const int bottom = static_cast<int>(now & 0xFFFFFFFFu);
      const int k = std::min(count, (down ? std::min(bottom, top_limit_) : bottom) - top);
      if (k <= 0) return false;
      const uint64_t next = down ? Pack(top + k, bottom) : Pack(top, bottom - k);
      if (free_.compare_exchange_weak(now, next, std::memory_order_relaxed)) {
        begin = down ? top : bottom - k;
        end = down ? top + k : bottom;
        return true;
      }
    }
  }

  int Top() const { return static_cast<int>(free_.load(std::memory_order_relaxed) >> 32); }
  // Rows not claimed yet.
  int Free() const {
    const uint64_t now = free_.load(std::memory_order_relaxed);
    return std::max(static_cast<int>(now & 0xFFFFFFFFu) - static_cast<int>(now >> 32), 0);
  }

 private:
  static uint64_t Pack(int top, int bottom) {
    return static_cast<uint64_t>(static_cast<uint32_t>(top)) << 32 | static_cast<uint32_t>(bottom);
  }
  std::atomic<uint64_t> free_;
  int top_limit_;
};

// Rows a sweep of the census mode claims at a time: few, so the sweeps meet within a few
// rows of work of each other; a claim is one compare-and-swap on a word both cores write.
constexpr int kRowsPerClaim = 4;

// Local method: box-aggregated Hamming costs, winner-takes-all, then the median and filling,
// all in one parallel region. Two sweeps share the rows: one from the top down, one from the
// bottom up, each claiming a few rows at a time until they meet, so a worker that wakes late
// or is preempted leaves its rows to the other instead of making the call wait (fixed halves
// did). Each sweep does everything for its rows on its own: the census rows its cost window
// reads (a few rows ahead of it, into rings; the rows past the meeting point, r and a census
// chunk at most, are made by both), the window sliding over its rows with the horizontal box
// and the winners, and the median and filling of its rows a few rows behind. The median of the
// two rows at the meeting point reads raw rows of both sweeps and runs after the region. One
// hand-over to the pool per call; nothing but the allocation of the map and those two rows is
// serial. The same maps as the image-wide stages: the same descriptors, each window sum the
// same rows (clamped at the image's borders), each median the same nine values, whichever
// sweep makes them.
// `top_rows` >= 0 (tests): both sweeps run one after the other on the calling thread, the top
// one claiming at most that many rows.
void CensusLocal(internal::DisparityWorkspace& ws, const cv::Mat& left, const cv::Mat& right,
                 const DisparityOptions& options, int num_disparities, int threads, int x_offset,
                 DisparityResult& result, int top_rows = -1) {
  const int w = left.cols;
  const int h = left.rows;
  const int stride = internal::CostStride(num_disparities);
  const int r = options.aggregation_window / 2;
  const internal::WinnerOptions winner = WinnerFrom(options, num_disparities);
  const size_t row_size = static_cast<size_t>(w) * stride;
  const CensusOptions census{options.census_width, options.census_height, 1};
  const int rx = census.window_width / 2;
  const int ry = census.window_height / 2;
  const bool median = options.median_filter;
  result.disparity.create(left.size(), CV_32FC1);
  const int sweeps = top_rows >= 0 ? 2 : internal::WorkerCount(threads, std::min(h, 2));
  double stage_ms[2][3] = {};
  size_t valid[2] = {};  // finite pixels of the rows each sweep finished
  RowClaims claims(h, top_rows >= 0 ? top_rows : h);
  // The window first reads rows up to 2r + 1 from where it starts, then one new row per step,
  // which the census chunk made at most kCensusRowsAhead rows before: nothing in the ring is
  // overwritten before it is read.
  const int ring_rows = std::min(2 * r + 2 + kCensusRowsAhead, h);
  // The median of row j reads raw rows j - 1 .. j + 1 and runs at most kCensusRowsAhead rows
  // behind the winners; the two rows at the meeting point read the sweeps' last two rows.
  const int raw_ring_rows = std::min(kCensusRowsAhead + 4, h);
  // Finished rows: median (when on), filling and the density's count, while they are in the cache.
  auto finish = [&](int sweep, int y_begin, int y_end, auto&& raw_row) {
    if (y_end <= y_begin) return;
    Stopwatch post;
    for (int y = y_begin; y < y_end; ++y) {
      float* out = result.disparity.ptr<float>(y);
      // The raw rows are replicated where they end, which is only at the image's borders.
      if (median) internal::Median3x3Row(raw_row(std::max(y - 1, 0)), raw_row(y), raw_row(std::min(y + 1, h - 1)), w, out);
      if (options.fill_invalid) FillInvalidRow(out, w);
      valid[sweep] += FiniteCount(out, w);
    }
    stage_ms[sweep][2] += post.ElapsedMs();
  };

  internal::ParallelJobs(sweeps, top_rows >= 0 ? 1 : sweeps, [&](int sweep) {
    internal::LocalBandBuffers& b = ws.bands[sweep];
    const bool down = sweep == 0;
    const int step = down ? 1 : -1;
    Stopwatch stage;
    int begin = 0;
    int end = 0;
    // A sweep that starts late, when the other one has nearly finished, leaves the rest to it:
    // starting costs the census and cost rows of a window (2r + 1 rows and a census chunk), more
    // than the other takes for a few more rows. (The other one has claimed rows, so it goes on
    // until none are left; when tests stop the top sweep early the bottom one must go on.)
    const int free = claims.Free();
    if (top_rows < 0 && free < h && free < 2 * r + 2 * kCensusRowsAhead) return;
    if (!claims.Claim(down, kRowsPerClaim, begin, end)) return;

    // Census rows, made a chunk at a time a few rows ahead of the cost window that reads them,
    // into rings that hold the rows made but not yet read (row y at y % ring_rows). A chunk's
    // grey rows are padded as CensusPrepare pads the whole image: a ROI of a bigger image (a
    // crop, and these rows of it) takes its border from the pixels around it where there are
    // some (OpenCV's copyMakeBorder), so the rows above and below are the image's own and only
    // the image's edges are replicated.
    b.left_ring.resize(static_cast<size_t>(w) * ring_rows);
    b.right_reversed_ring.resize(static_cast<size_t>(w) * ring_rows);
    auto make_census = [&](int first_row, int last_row) {  // rows first_row .. last_row - 1
      const cv::Range grey_rows(first_row, last_row);
      cv::copyMakeBorder(left.rowRange(grey_rows), b.padded_left, ry, ry, rx, rx, cv::BORDER_REPLICATE);
      cv::copyMakeBorder(right.rowRange(grey_rows), b.padded_right, ry, ry, rx, rx, cv::BORDER_REPLICATE);
      // In runs of consecutive ring slots (a run ends where the ring wraps).
      for (int y = first_row; y < last_row;) {
        const int slot = y % ring_rows;
        const int run = std::min(last_row - y, ring_rows - slot);
        const int k = y - first_row;  // the run's first row among the chunk's
        const size_t offset = static_cast<size_t>(slot) * w;
        internal::CensusRowsInto(b.padded_left, census, w, k, k + run, b.left_ring.data() + offset);
        internal::CensusRowsInto(b.padded_right, census, w, k, k + run, b.right_reversed_ring.data() + offset, true);
        y += run;
      }
    };
    // Rows made so far: [made_begin, made_end), growing in the sweep's direction.
    int made_begin = down ? 0 : h;
    int made_end = down ? 0 : h;
    auto census_through = [&](int row) {  // the row (clamped to the image) is made
      Stopwatch made;
      row = std::clamp(row, 0, h - 1);
      if (down && row >= made_end) {
        const int next = std::min(std::max(row + 1, made_end + kCensusRowsAhead), h);
        make_census(made_end, next);
        made_end = next;
      } else if (!down && row < made_begin) {
        const int next = std::max(std::min(row, made_begin - kCensusRowsAhead), 0);
        make_census(next, made_begin);
        made_begin = next;
      }
      stage_ms[sweep][0] += made.ElapsedMs();
    };
    internal::CensusRowSource source;
    source.left = b.left_ring.data();
    source.right_reversed = b.right_reversed_ring.data();
    source.width = w;
    source.height = h;
    source.ring_rows = ring_rows;
    source.bit_count = census.BitCount();

    // The raw rows go to the sweep's ring when a median follows, else straight to the map.
    if (median) b.raw.create(raw_ring_rows, w, CV_32FC1);
    auto raw_row = [&](int y) {
      return median ? b.raw.ptr<float>(y % raw_ring_rows) : result.disparity.ptr<float>(y);
    };
    // Rows whose median needs only this sweep's raw rows are finished in batches; the row next
    // to the other sweep's rows waits (see below).
    const int first_row = down ? begin : end - 1;
    int finished = first_row;  // the next row to finish (down: finished .. ; up: .. finished)
    int y = first_row;
    census_through(y + step * r);
    b.window.Start(source, num_disparities, r, y, step);
    b.box.resize(row_size);
    for (;;) {
      // Horizontal box over the vertical sums (borders replicated) and the winners, fused.
      internal::BoxSelectDisparityRow(b.window.Vertical(), w, stride, r, winner, b.winner, b.box.data(), raw_row(y));
      ShiftRow(raw_row(y), w, options.min_disparity, x_offset);
      // With the median, the rows before y (in the sweep's direction) have their raw neighbours.
      const int ready = median ? y : y + step;  // rows strictly before `ready` can be finished
      if (down && ready - finished >= kCensusRowsAhead) {
        finish(sweep, finished, ready, raw_row);
        finished = ready;
      } else if (!down && finished - ready >= kCensusRowsAhead) {
        finish(sweep, ready + 1, finished + 1, raw_row);
        finished = ready;
      }
      y += step;
      if (y == (down ? end : begin - 1)) {
        if (!claims.Claim(down, kRowsPerClaim, begin, end)) break;
      }
      census_through(y + step * r);
      b.window.Advance();
    }
    // The sweep's last row (y - step) is next to the other sweep's first one: without the
    // median it is finished here, with it after the region.
    const int last = y - step;
    if (down) {
      finish(sweep, finished, median ? last : last + 1, raw_row);
    } else {
      finish(sweep, median ? last + 1 : last, finished + 1, raw_row);
    }
    stage_ms[sweep][1] = stage.ElapsedMs() - stage_ms[sweep][0] - stage_ms[sweep][2];
  });
  if (median) {
    // The rows on both sides of the meeting point m: row m - 1 (the top sweep's last) reads raw
    // row m of the bottom sweep, row m reads raw row m - 1. Rows above m are in the top sweep's
    // ring, the rest in the bottom one's (its last two rows are still there).
    const int m = claims.Top();
    auto raw_row = [&](int y) {
      const internal::LocalBandBuffers& b = ws.bands[y < m || sweeps == 1 ? 0 : 1];
      return b.raw.ptr<float>(y % raw_ring_rows);
    };
    finish(0, std::max(m - 1, 0), std::min(m + 1, h), raw_row);
  }
  // As DisparityDensity(result.disparity) counts it.
  const size_t total = static_cast<size_t>(w) * static_cast<size_t>(h);
  result.density = total == 0 ? 0.0 : static_cast<double>(valid[0] + valid[1]) / static_cast<double>(total);
  // Each stage's time: the longer sweep's.
  result.timings.census_ms = std::max(stage_ms[0][0], stage_ms[1][0]);
  result.timings.matching_ms = std::max(stage_ms[0][1], stage_ms[1][1]);
  result.timings.postprocess_ms = std::max(stage_ms[0][2], stage_ms[1][2]);
}

void Sgm(internal::DisparityWorkspace& ws, const cv::Mat& gray, const DisparityOptions& options, int num_disparities,
         int threads, int x_offset, cv::Mat& disparity) {
  internal::SgmParams params;
  params.num_disparities = num_disparities;
  params.paths = options.sgm_paths;
  params.p1 = options.sgm_p1;
  params.p2 = options.sgm_p2;
  params.local_radius = options.sgm_subpixel_window > 0 ? options.sgm_subpixel_window / 2 : -1;
  params.p2_intensity_scale = options.sgm_p2_intensity_scale;
  params.gray = options.sgm_p2_intensity_scale > 0 ? gray.ptr<uint8_t>(0) : nullptr;
  params.threads = threads;
  const internal::WinnerOptions winner = WinnerFrom(options, num_disparities);
  const int stride = internal::CostStride(num_disparities);
  const int width = ws.census_left.width;
  const int local_radius = std::max(params.local_radius, 0);
  internal::SgmAggregate(ws.census_left, ws.right_reversed, params, ws.sgm,
                         [&](int y, const uint16_t* sums, const uint16_t* local_vertical, int worker) {
                           internal::SelectDisparityRow(sums, width, stride, winner, ws.sgm_winner[worker],
                                                        disparity.ptr<float>(y), local_vertical, local_radius);
                           ShiftRow(disparity.ptr<float>(y), width, options.min_disparity, x_offset);
                         });
}

// Disparity of two grey images of the same size (no range check against the width: pixels
// closer than d to the left border simply have fewer candidates).
// `right` is the right image shifted by options.min_disparity columns (see ComputeRange) and
// x_offset the left crop's column in the full image: the result is shifted back and pixels
// whose match falls left of the right image are invalid, before the median and filling. The
// census mode also sets the result's density (of the whole map); the SGM mode leaves it 0.
DisparityResult ComputeOnGray(internal::DisparityWorkspace& ws, const cv::Mat& left, const cv::Mat& right,
                              const DisparityOptions& options, int threads, int x_offset) {
  DisparityResult result;
  const int dmin = options.min_disparity;
  const int n = std::min(options.max_disparity - dmin + 1, left.cols);
  if (options.method == DisparityMethod::kCensus) {
    CensusLocal(ws, left, right, options, n, threads, x_offset, result);
    return result;
  }
  Stopwatch stage;
  if (internal::WorkerCount(threads, 2) >= 2) {
    // Both images in one parallel region, as small jobs of rows handed out one at a time: with
    // one fixed job per image the pool's second thread often woke too late and the calling
    // thread did both (the census ran mostly serially).
    const CensusOptions one{options.census_width, options.census_height, 1};
    internal::CensusPrepare(left, one, ws.padded, ws.census_left);
    internal::CensusPrepare(right, one, ws.padded_right, ws.census_right);
    ws.right_reversed.resize(ws.census_right.bits.size());
    const int chunks = (left.rows + kRowsPerJob - 1) / kRowsPerJob;
    internal::ParallelJobs(2 * chunks, 2, [&](int job) {
      const int y_begin = (job / 2) * kRowsPerJob;
      const int y_end = std::min(y_begin + kRowsPerJob, left.rows);
      if (job % 2 == 0) {
        internal::CensusRows(ws.padded, one, ws.census_left, y_begin, y_end);
      } else {
        internal::CensusRows(ws.padded_right, one, ws.census_right, y_begin, y_end);
        ReverseRows(ws.census_right, ws.right_reversed, y_begin, y_end);
      }
    });
  } else {
    const CensusOptions census_options{options.census_width, options.census_height, threads};
    internal::CensusInto(left, census_options, ws.padded, ws.census_left);
    internal::CensusInto(right, census_options, ws.padded_right, ws.census_right);
    ws.right_reversed.resize(ws.census_right.bits.size());
    ReverseRows(ws.census_right, ws.right_reversed, 0, ws.census_right.height);
  }
  result.timings.census_ms = stage.ElapsedMs();

  stage.Restart();
  result.disparity.create(left.size(), CV_32FC1);
  // The intensity-adaptive penalty reads the left image row by row: make it continuous.
  const cv::Mat gray = left.isContinuous() ? left : left.clone();
  Sgm(ws, gray, options, n, threads, x_offset, result.disparity);
  result.timings.matching_ms = stage.ElapsedMs();

  stage.Restart();
  if (options.median_filter) {
    cv::Mat filtered(result.disparity.size(), CV_32FC1);
    // Row jobs handed out one at a time (see the census above).
    const int rows = result.disparity.rows;
    internal::ParallelJobs((rows + kRowsPerJob - 1) / kRowsPerJob, internal::WorkerCount(threads, rows),
                           [&](int job) {
                             internal::Median3x3Rows(result.disparity, filtered, job * kRowsPerJob,
                                                     std::min((job + 1) * kRowsPerJob, rows));
                           });
    result.disparity = filtered;
  }
  if (options.fill_invalid) FillInvalid(result.disparity);
  result.timings.postprocess_ms = stage.ElapsedMs();
  return result;
}

// Disparity of the left image's `rect` (with the context it needs already included) over
// min..max disparity: the right crop is taken min_disparity columns further left, so the
// matcher searches 0 .. max - min and the result is shifted back. Columns whose match would
// fall left of the right image are invalid.
DisparityResult ComputeRange(internal::DisparityWorkspace& ws, const cv::Mat& left, const cv::Mat& right,
                             const cv::Rect& rect, const DisparityOptions& options, int threads) {
  const int dmin = options.min_disparity;
  cv::Mat right_crop;
  if (dmin == 0) {
    right_crop = right(rect);
  } else {
    const int x0 = rect.x - dmin;
    const int pad = std::max(0, -x0);
    const cv::Rect inside(std::max(x0, 0), rect.y, rect.width - pad, rect.height);
    cv::copyMakeBorder(right(inside), right_crop, 0, 0, pad, 0, cv::BORDER_REPLICATE);
  }
  return ComputeOnGray(ws, left(rect), right_crop, options, threads, rect.x);
}

Status CheckPair(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty()) return MakeError(ErrorCode::kInvalidArgument, "left image is empty");
  if (right.empty()) return MakeError(ErrorCode::kInvalidArgument, "right image is empty");
  for (const auto& [image, what] : {std::pair{&left, "left image"}, std::pair{&right, "right image"}}) {
    if (image->type() != CV_8UC1 && image->type() != CV_8UC3) {
      return MakeError(ErrorCode::kUnsupported, std::string(what) + " has type " + TypeName(image->type()) +
                                                    ", expected 8UC1 grey or 8UC3 BGR");
    }
  }
  if (left.type() != right.type()) {
    return MakeError(ErrorCode::kInvalidArgument, "left and right images differ in type: " +
                                                      TypeName(left.type()) + " vs " + TypeName(right.type()));
  }
  return CheckSameSize(left, right, "left and right images");
}

// Grey version of an 8-bit image, converted into `storage` when it is BGR.
const cv::Mat& Gray(const cv::Mat& image, cv::Mat& storage) {
  if (image.type() == CV_8UC1) return image;
  cv::cvtColor(image, storage, cv::COLOR_BGR2GRAY);
  return storage;
}

}  // namespace

StereoMatcher::StereoMatcher(const DisparityOptions& options) : options_(options) {}
StereoMatcher::StereoMatcher(StereoMatcher&&) noexcept = default;
StereoMatcher& StereoMatcher::operator=(StereoMatcher&&) noexcept = default;
StereoMatcher::~StereoMatcher() = default;

Expected<StereoMatcher> StereoMatcher::Create(const DisparityOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  return StereoMatcher(options);
}

internal::DisparityWorkspace& StereoMatcher::Workspace(size_t index) {
  while (workspaces_.size() <= index) workspaces_.push_back(std::make_unique<internal::DisparityWorkspace>());
  return *workspaces_[index];
}

Expected<DisparityResult> StereoMatcher::Compute(const cv::Mat& left, const cv::Mat& right) {
  Stopwatch total;
  ANTHESIS_RETURN_IF_ERROR(CheckPair(left, right));
  if (options_.max_disparity >= left.cols) {
    return MakeError(ErrorCode::kInvalidArgument, "max disparity " + std::to_string(options_.max_disparity) +
                                                      " is not smaller than the image width " +
                                                      std::to_string(left.cols));
  }
  try {
    internal::DisparityWorkspace& ws = Workspace(0);
    const cv::Mat& gl = Gray(left, ws.gray_left);
    const cv::Mat& gr = Gray(right, ws.gray_right);
    DisparityResult result = ComputeRange(ws, gl, gr, cv::Rect(0, 0, gl.cols, gl.rows), options_, options_.threads);
    // The census mode counted it in its bands.
    if (options_.method != DisparityMethod::kCensus) result.density = DisparityDensity(result.disparity);
    result.timings.total_ms = total.ElapsedMs();
    return result;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("disparity failed: ") + e.what());
  }
}

Expected<DisparityResult> StereoMatcher::ComputeInRois(const cv::Mat& left, const cv::Mat& right,
                                                       const std::vector<cv::Rect>& rois) {
  std::vector<DisparityRoi> ranged;
  for (const cv::Rect& r : rois) ranged.push_back({r, -1, -1});
  return ComputeInRois(left, right, ranged);
}

Expected<DisparityResult> StereoMatcher::ComputeInRois(const cv::Mat& left, const cv::Mat& right,
                                                       const std::vector<DisparityRoi>& rois) {
  Stopwatch total;
  ANTHESIS_RETURN_IF_ERROR(CheckPair(left, right));
  DisparityResult result;
  result.disparity.create(left.size(), CV_32FC1);
  FillInvalidDisparity(result.disparity);
  auto timings = ComputeInRoisInto(left, right, rois, result.disparity);
  if (!timings.ok()) return timings.error();
  result.timings = *timings;
  // The density over the ROIs' pixels, marked only within their bounding box.
  const cv::Rect image(0, 0, left.cols, left.rows);
  cv::Rect bounds;
  for (const DisparityRoi& roi : rois) {
    const cv::Rect c = roi.rect & image;
    bounds = bounds.empty() ? c : (bounds | c);
  }
  cv::Mat roi_mask(bounds.size(), CV_8UC1, cv::Scalar(0));
  for (const DisparityRoi& roi : rois) roi_mask((roi.rect & image) - bounds.tl()).setTo(255);
  result.density = rois.empty() ? 0.0 : DisparityDensity(result.disparity(bounds), roi_mask);
  result.timings.total_ms = total.ElapsedMs();
  return result;
}

Expected<DisparityTimings> StereoMatcher::ComputeInRoisInto(const cv::Mat& left, const cv::Mat& right,
                                                            const std::vector<DisparityRoi>& rois,
                                                            cv::Mat& disparity) {
  Stopwatch total;
  ANTHESIS_RETURN_IF_ERROR(CheckPair(left, right));
  if (disparity.type() != CV_32FC1 || disparity.size() != left.size()) {
    return MakeError(ErrorCode::kInvalidArgument, "the disparity map to write into must be CV_32FC1 of the left image's size");
  }
  const cv::Rect image(0, 0, left.cols, left.rows);
  std::vector<cv::Rect> clipped;
  std::vector<DisparityOptions> ranges;
  for (const DisparityRoi& roi : rois) {
    const cv::Rect c = roi.rect & image;
    if (c.empty()) {
      return MakeError(ErrorCode::kInvalidArgument, "ROI " + std::to_string(roi.rect.x) + "," +
                                                        std::to_string(roi.rect.y) + " " + std::to_string(roi.rect.width) +
                                                        "x" + std::to_string(roi.rect.height) +
                                                        " is empty or outside the image");
    }
    DisparityOptions o = options_;
    if (roi.min_disparity >= 0) o.min_disparity = std::max(roi.min_disparity, options_.min_disparity);
    if (roi.max_disparity >= 0) o.max_disparity = std::min(roi.max_disparity, options_.max_disparity);
    if (o.min_disparity >= o.max_disparity) {
      return MakeError(ErrorCode::kInvalidArgument, "ROI disparity range " + std::to_string(roi.min_disparity) + ".." +
                                                        std::to_string(roi.max_disparity) +
                                                        " is empty within the matcher's range");
    }
    clipped.push_back(c);
    ranges.push_back(o);
  }
  // Context around each ROI: the census and aggregation windows, a run-in for SGM paths, and
  // the disparity range to the left (where the right-image matches are).
  const int run_in = options_.method == DisparityMethod::kSgm ? options_.sgm_run_in_px : 0;
  const int context_x = options_.census_width / 2 + options_.aggregation_window / 2 + 2 + run_in;
  const int context_y = options_.census_height / 2 + options_.aggregation_window / 2 + 2 + run_in;

  DisparityTimings timings;
  std::vector<DisparityResult> parts(clipped.size());
  std::vector<cv::Rect> crops(clipped.size());
  for (size_t i = 0; i < clipped.size(); ++i) {
    const cv::Rect& c = clipped[i];
    const int x0 = std::max(0, c.x - (ranges[i].max_disparity - ranges[i].min_disparity) - context_x);
    const int x1 = std::min(left.cols, c.x + c.width + context_x);
    const int y0 = std::max(0, c.y - context_y);
    const int y1 = std::min(left.rows, c.y + c.height + context_y);
    crops[i] = cv::Rect(x0, y0, x1 - x0, y1 - y0);
  }
  try {
    // Several ROIs: one ROI at a time per worker; a single ROI: split it between the workers.
    const bool several = clipped.size() > 1;
    const int workers = several ? internal::WorkerCount(options_.threads, static_cast<int>(clipped.size())) : 1;
    Workspace(static_cast<size_t>(workers - 1));  // one workspace per worker
    const cv::Mat& gl = Gray(left, workspaces_[0]->gray_left);
    const cv::Mat& gr = Gray(right, workspaces_[0]->gray_right);
    // Largest crop first, each worker taking the next one when it is free: flowers differ
    // several-fold in size, and fixed halves of the list left one core idle.
    std::vector<int> order(clipped.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return static_cast<long>(crops[a].area()) * (ranges[a].max_disparity - ranges[a].min_disparity) >
             static_cast<long>(crops[b].area()) * (ranges[b].max_disparity - ranges[b].min_disparity);
    });
    std::atomic<size_t> next{0};
    internal::RunWorkers(workers, [&](int worker) {
      internal::DisparityWorkspace& ws = *workspaces_[static_cast<size_t>(worker)];
      for (size_t k = next++; k < order.size(); k = next++) {
        const int i = order[k];
        parts[i] = ComputeRange(ws, gl, gr, crops[i], ranges[i], several ? 1 : options_.threads);
      }
    });
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("disparity failed: ") + e.what());
  }
  for (size_t i = 0; i < clipped.size(); ++i) {
    const cv::Rect& c = clipped[i];
    const cv::Rect local(c.x - crops[i].x, c.y - crops[i].y, c.width, c.height);
    parts[i].disparity(local).copyTo(disparity(c));
    timings.census_ms += parts[i].timings.census_ms;
    timings.matching_ms += parts[i].timings.matching_ms;
    timings.postprocess_ms += parts[i].timings.postprocess_ms;
  }
  timings.total_ms = total.ElapsedMs();
  return timings;
}

namespace internal {

Expected<DisparityResult> CensusSweepsMeetingAt(const cv::Mat& left, const cv::Mat& right,
                                                const DisparityOptions& options, int top_rows) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckPair(left, right));
  if (left.type() != CV_8UC1 || options.method != DisparityMethod::kCensus || options.min_disparity != 0 ||
      options.max_disparity >= left.cols || top_rows < 0 || top_rows > left.rows) {
    return MakeError(ErrorCode::kInvalidArgument, "CensusSweepsMeetingAt: grey images, the census mode, "
                                                  "min disparity 0, max disparity < width, 0 <= top rows <= height");
  }
  DisparityWorkspace ws;
  DisparityResult result;
  CensusLocal(ws, left, right, options, options.max_disparity + 1, 2, 0, result, top_rows);
  return result;
}

}  // namespace internal

Expected<DisparityResult> ComputeDisparity(const cv::Mat& left, const cv::Mat& right,
                                           const DisparityOptions& options) {
  auto matcher = StereoMatcher::Create(options);
  if (!matcher.ok()) return matcher.error();
  return matcher->Compute(left, right);
}

Expected<DisparityResult> ComputeDisparityInRois(const cv::Mat& left, const cv::Mat& right,
                                                 const std::vector<cv::Rect>& rois,
                                                 const DisparityOptions& options) {
  auto matcher = StereoMatcher::Create(options);
  if (!matcher.ok()) return matcher.error();
  return matcher->ComputeInRois(left, right, rois);
}

}  // namespace anthesis::vision
