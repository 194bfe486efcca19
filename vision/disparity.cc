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
  if (sgm_p1 < 0 || sgm_p2 < sgm_p1 || sgm_p2 > 1000) {
    return bad("SGM penalties must satisfy 0 <= P1 <= P2 <= 1000 (got P1 " + std::to_string(sgm_p1) +
               ", P2 " + std::to_string(sgm_p2) + ")");
  }
  if (threads < 0) return bad("threads must be >= 0");
  return Status::Ok();
}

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
    // Finite: the exponent bits not all set (as std::isfinite), counted branch-free so the
    // loops vectorise (this scan of the whole map was a serial part of a 2-core disparity).
    uint32_t row_valid = 0;
    if (m == nullptr) {
      for (int x = 0; x < disparity.cols; ++x) {
        row_valid += (std::bit_cast<uint32_t>(d[x]) & 0x7F800000u) != 0x7F800000u ? 1u : 0u;
      }
      total += static_cast<size_t>(disparity.cols);
    } else {
      uint32_t row_total = 0;
      for (int x = 0; x < disparity.cols; ++x) {
        const uint32_t inside = m[x] != 0 ? 1u : 0u;
        row_total += inside;
        row_valid += inside & ((std::bit_cast<uint32_t>(d[x]) & 0x7F800000u) != 0x7F800000u ? 1u : 0u);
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

// Scratch of the local method for one band of rows: the band's own census rows (its rows and
// the halo its windows need), the cost window, and its raw disparity rows before the median.
struct LocalBandBuffers {
  cv::Mat padded_left;  // the band's census rows of each image with the census window's border
  cv::Mat padded_right;
  CensusImage census_left;   // the census rows the band reads (BandRows::census_begin on)
  CensusImage census_right;
  std::vector<uint64_t> right_reversed;  // census_right's rows, each reversed
  CostWindow window;  // the cost rows inside the vertical window and their sums
  std::vector<uint16_t> box;
  WinnerScratch winner;
  cv::Mat raw;  // the band's disparity rows (and one more on each inner side) before the median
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
  LocalBandBuffers bands[2];  // the census mode's bands (one per worker)
  SgmWorkspace sgm;
  WinnerScratch sgm_winner[2];
};

}  // namespace internal

namespace {

// Background filling along rows: an invalid run takes the smaller of the disparities at its
// two ends (one end at the border); each end is the median of up to three valid pixels
// there, since the pixel right at an occlusion edge is often off. Rows with no valid pixel
// stay invalid.
void FillInvalid(cv::Mat& disparity) {
  const float inf = std::numeric_limits<float>::infinity();
  for (int y = 0; y < disparity.rows; ++y) {
    float* d = disparity.ptr<float>(y);
    const int w = disparity.cols;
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

// Rows of the census mode's band [y_begin, y_end) out of `rows`: the disparity rows it computes
// (with the median, one more on each inner side, which the median of its edge rows reads) and
// the census rows their cost windows read (radius r more, clamped to the image, as the window
// clamps).
struct BandRows {
  int disparity_begin = 0;
  int disparity_end = 0;
  int census_begin = 0;
  int census_end = 0;
};

BandRows RowsOfBand(int y_begin, int y_end, int rows, int r, bool median) {
  BandRows b;
  b.disparity_begin = median ? std::max(y_begin - 1, 0) : y_begin;
  b.disparity_end = median ? std::min(y_end + 1, rows) : y_end;
  b.census_begin = std::max(b.disparity_begin - r, 0);
  b.census_end = std::min(b.disparity_end + r, rows);
  return b;
}

// Local method: box-aggregated Hamming costs, winner-takes-all, then the median and filling,
// all in one parallel region. The rows are split into bands, one per worker; each band does
// everything for its rows on its own: the census transform of the rows it needs (its rows and a
// halo, into its own buffers: the halo rows are computed by both neighbours), the Hamming
// cost window sliding down the band with the horizontal box and the winners, and the median
// of its rows from its raw rows (one more on each inner side). No band waits for another, so
// there is one hand-over to the pool per call (the census, matching and median regions were
// three) and a worker that wakes late leaves nothing half done; nothing but the allocation of
// the map is serial. The same maps as the image-wide stages: the halo rows are the same
// descriptors, each window sum the same rows (clamped at the image's borders, which the bands'
// census rows reach where the image does), each median the same nine values.
void CensusLocal(internal::DisparityWorkspace& ws, const cv::Mat& left, const cv::Mat& right,
                 const DisparityOptions& options, int num_disparities, int threads, int x_offset,
                 DisparityResult& result) {
  const int w = left.cols;
  const int h = left.rows;
  const int stride = internal::CostStride(num_disparities);
  const int r = options.aggregation_window / 2;
  const internal::WinnerOptions winner = WinnerFrom(options, num_disparities);
  const size_t row_size = static_cast<size_t>(w) * stride;
  const CensusOptions census{options.census_width, options.census_height, 1};
  const int rx = census.window_width / 2;
  const int ry = census.window_height / 2;
  result.disparity.create(left.size(), CV_32FC1);
  const int bands = internal::WorkerCount(threads, std::min(h, 2));
  double stage_ms[2][3] = {};

  internal::ParallelJobs(bands, bands, [&](int band) {
    internal::LocalBandBuffers& b = ws.bands[band];
    const int y_begin = static_cast<int>(static_cast<long>(h) * band / bands);
    const int y_end = static_cast<int>(static_cast<long>(h) * (band + 1) / bands);
    const BandRows rows = RowsOfBand(y_begin, y_end, h, r, options.median_filter);
    Stopwatch stage;

    // Census rows census_begin .. census_end - 1, as a census image of their own, from the
    // band's own padded rows. Padded as CensusPrepare pads the whole image: a ROI of a bigger
    // image (a crop, and these rows of it) takes its border from the pixels around it where
    // there are some (OpenCV's copyMakeBorder), so the rows above and below are the image's
    // own and only the image's edges are replicated.
    const int census_rows = rows.census_end - rows.census_begin;
    for (auto [gray, padded, image] :
         {std::tuple{&left, &b.padded_left, &b.census_left}, std::tuple{&right, &b.padded_right, &b.census_right}}) {
      cv::copyMakeBorder(gray->rowRange(rows.census_begin, rows.census_end), *padded, ry, ry, rx, rx,
                         cv::BORDER_REPLICATE);
      image->width = w;
      image->height = census_rows;
      image->bit_count = census.BitCount();
      image->bits.resize(static_cast<size_t>(w) * census_rows);
    }
    b.right_reversed.resize(b.census_right.bits.size());
    // The descriptors are made a few rows ahead of the cost window that reads them (rather than
    // all of the band's first), so they are still in the core's cache when it does.
    int census_done = 0;
    auto census_up_to = [&](int row) {  // rows 0 .. row (local, clamped) are made
      const int end = std::min(row + 1, census_rows);
      if (end <= census_done) return;
      const int next = std::min(std::max(end, census_done + kCensusRowsAhead), census_rows);
      internal::CensusRows(b.padded_left, census, b.census_left, census_done, next);
      internal::CensusRows(b.padded_right, census, b.census_right, census_done, next);
      ReverseRows(b.census_right, b.right_reversed, census_done, next);
      census_done = next;
    };
    // The raw rows go to the band's own rows when a median follows, else straight to the map.
    const int raw_rows = rows.disparity_end - rows.disparity_begin;
    cv::Mat raw = result.disparity.rowRange(rows.disparity_begin, rows.disparity_end);
    if (options.median_filter) {
      b.raw.create(raw_rows, w, CV_32FC1);
      raw = b.raw;
    }
    cv::Mat out = result.disparity.rowRange(rows.disparity_begin, rows.disparity_end);
    const int out_begin = y_begin - rows.disparity_begin;  // the band's rows among the raw ones
    const int out_end = y_end - rows.disparity_begin;
    // Median (when on) and filling of the band's rows below `end` (local) not done yet, a few
    // at a time while their raw rows are in the cache.
    int finished = out_begin;
    auto finish_below = [&](int end) {
      end = std::min(end, out_end);
      if (end <= finished) return;
      Stopwatch post;
      // The raw rows are replicated where they end, which is only at the image's borders.
      if (options.median_filter) internal::Median3x3Rows(b.raw, out, finished, end);
      if (options.fill_invalid) {
        cv::Mat rows_done = out.rowRange(finished, end);
        FillInvalid(rows_done);
      }
      finished = end;
      stage_ms[band][2] += post.ElapsedMs();
    };
    const int first = rows.disparity_begin - rows.census_begin;  // the first raw row's census row
    census_up_to(first + r);
    stage_ms[band][0] += stage.ElapsedMs();
    b.window.Start(b.census_left, b.right_reversed, num_disparities, r, first, 1);
    b.box.resize(row_size);
    for (int i = 0; i < raw_rows; ++i) {
      // Horizontal box over the vertical sums (borders replicated) and the winners, fused.
      internal::BoxSelectDisparityRow(b.window.Vertical(), w, stride, r, winner, b.winner, b.box.data(),
                                      raw.ptr<float>(i));
      ShiftRow(raw.ptr<float>(i), w, options.min_disparity, x_offset);
      // Row j's median reads raw rows j - 1 .. j + 1: rows below i are ready (with the median).
      const int ready = options.median_filter ? i : i + 1;
      if (ready - finished >= kCensusRowsAhead) finish_below(ready);
      if (i + 1 < raw_rows) {
        if (first + i + 1 + r >= census_done) {
          Stopwatch made;
          census_up_to(first + i + 1 + r);
          stage_ms[band][0] += made.ElapsedMs();
        }
        b.window.Advance();
      }
    }
    finish_below(raw_rows);
    stage_ms[band][1] = stage.ElapsedMs() - stage_ms[band][0] - stage_ms[band][2];
  });
  // Each stage's time: the longer band's.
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
// whose match falls left of the right image are invalid, before the median and filling.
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
    result.density = DisparityDensity(result.disparity);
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
  const int run_in = options_.method == DisparityMethod::kSgm ? 16 : 0;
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
