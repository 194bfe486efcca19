#include "vision/internal/sgm.h"

#include <algorithm>

#include "vision/internal/parallel.h"

namespace anthesis::vision::internal {

namespace {

constexpr int16_t kInfinity = 0x3FFF;  // above any path cost, and safe to add P1/P2 to

// One path step: cur[d] = c[d] + min(prev[d], prev[d -+ 1] + P1, min(prev) + P2) - min(prev).
// prev/cur point at the first disparity of a padded vector (prev[-1], prev[n] = kInfinity).
// Adds the result into sums (or stores it, for the first path of a pass) and returns min(cur).
template <bool kFirstPath>
inline int16_t PathStep(const uint8_t* __restrict c, const int16_t* __restrict prev, int16_t prev_min,
                        int n, int p1, int p2, int16_t* __restrict cur, uint16_t* __restrict sums) {
  const int16_t jump = static_cast<int16_t>(prev_min + p2);
  int16_t m = kInfinity;
  for (int d = 0; d < n; ++d) {
    const int16_t neighbour = static_cast<int16_t>(std::min(prev[d - 1], prev[d + 1]) + p1);
    const int16_t best = std::min(std::min(prev[d], jump), neighbour);
    const int16_t v = static_cast<int16_t>(best - prev_min + c[d]);
    cur[d] = v;
    if constexpr (kFirstPath) {
      sums[d] = static_cast<uint16_t>(v);
    } else {
      sums[d] = static_cast<uint16_t>(sums[d] + v);
    }
    m = std::min(m, v);
  }
  return m;
}

void InitPathRow(SgmPathRow& row, int width, int n) {
  row.lstride = RoundUp(n + 2, 16);
  row.values.assign(static_cast<size_t>(width) * row.lstride, kInfinity);
  row.minima.assign(static_cast<size_t>(width), 0);
}

inline int16_t* PathAt(SgmPathRow& row, int x) {
  return row.values.data() + static_cast<size_t>(x) * row.lstride + 1;
}

// One aggregation pass over the rows in order (forward: top to bottom, pixels left to right;
// backward: bottom to top, right to left). Its buffers hold the previous row between calls.
class SgmPass {
 public:
  SgmPass(int width, const SgmParams& params, bool forward, SgmPassBuffers& buffers)
      : width_(width), params_(params), forward_(forward), b_(buffers) {
    const int n = params.num_disparities;
    stride_ = CostStride(n);
    b_.costs.resize(static_cast<size_t>(width) * stride_);
    b_.zero.assign(static_cast<size_t>(RoundUp(n + 2, 16)), 0);
    InitPathRow(b_.horizontal[0], 1, n);
    InitPathRow(b_.horizontal[1], 1, n);
    for (int k = 0; k < 2; ++k) {
      InitPathRow(b_.vertical[k], width, n);
      if (params.paths == 8) {
        InitPathRow(b_.diagonal_minus[k], width, n);
        InitPathRow(b_.diagonal_plus[k], width, n);
      }
    }
  }

  uint8_t* CostBuffer() { return b_.costs.data(); }

  // Aggregates the next row (rows must come in pass order) from its costs c[x * stride + d]
  // into sums[x * stride + d].
  void ProcessRow(const uint8_t* costs, uint16_t* sums) {
    const int w = width_;
    const int n = params_.num_disparities;
    const int p1 = params_.p1;
    const int p2 = params_.p2;
    const int prev = row_count_ % 2;
    const int cur = 1 - prev;
    const bool first_row = row_count_ == 0;
    const int16_t* zero = b_.zero.data() + 1;
    const bool eight = params_.paths == 8;
    SgmPathRow* vertical = b_.vertical;
    SgmPathRow* dminus = b_.diagonal_minus;
    SgmPathRow* dplus = b_.diagonal_plus;

    for (int i = 0; i < w; ++i) {
      const int x = forward_ ? i : w - 1 - i;
      const uint8_t* c = costs + static_cast<size_t>(x) * stride_;
      uint16_t* s = sums + static_cast<size_t>(x) * stride_;

      // Along the row: from the previous pixel in pass order.
      SgmPathRow& h_prev = b_.horizontal[i % 2];
      SgmPathRow& h_cur = b_.horizontal[1 - i % 2];
      h_cur.minima[0] = PathStep<true>(c, i == 0 ? zero : PathAt(h_prev, 0), i == 0 ? 0 : h_prev.minima[0], n,
                                       p1, p2, PathAt(h_cur, 0), s);
      // Across rows: from the same column of the previous row.
      vertical[cur].minima[x] =
          PathStep<false>(c, first_row ? zero : PathAt(vertical[prev], x),
                          first_row ? 0 : vertical[prev].minima[x], n, p1, p2, PathAt(vertical[cur], x), s);
      if (eight) {
        const bool has_minus = !first_row && x > 0;
        const bool has_plus = !first_row && x + 1 < w;
        dminus[cur].minima[x] =
            PathStep<false>(c, has_minus ? PathAt(dminus[prev], x - 1) : zero,
                            has_minus ? dminus[prev].minima[x - 1] : 0, n, p1, p2, PathAt(dminus[cur], x), s);
        dplus[cur].minima[x] =
            PathStep<false>(c, has_plus ? PathAt(dplus[prev], x + 1) : zero,
                            has_plus ? dplus[prev].minima[x + 1] : 0, n, p1, p2, PathAt(dplus[cur], x), s);
      }
    }
    ++row_count_;
  }

 private:
  int width_;
  SgmParams params_;
  bool forward_;
  SgmPassBuffers& b_;
  int stride_ = 0;
  int row_count_ = 0;
};

}  // namespace

void SgmAggregate(const CensusImage& left, const std::vector<uint64_t>& right_reversed,
                  const SgmParams& params, SgmWorkspace& ws, const SgmRowCallback& finish_row) {
  const int w = left.width;
  const int h = left.height;
  const int n = params.num_disparities;
  const int stride = CostStride(n);
  const size_t row_size = static_cast<size_t>(w) * stride;
  const auto invalid_cost = static_cast<uint8_t>(left.bit_count);
  // Half of the rows hold the forward pass's sums, the other half the backward pass's.
  ws.stored.resize(row_size * h);
  ws.sums[0].resize(row_size);
  ws.sums[1].resize(row_size);
  SgmPass forward(w, params, true, ws.forward);
  SgmPass backward(w, params, false, ws.backward);
  const int local_radius = std::max(params.local_radius, 0);

  // Rows [begin, end) in pass order, storing their sums.
  auto store = [&](SgmPass& pass, int begin, int end, int step) {
    for (int y = begin; y != end; y += step) {
      HammingCostRow(left.Row(y), right_reversed.data() + static_cast<size_t>(y) * w, w, n, stride, invalid_cost,
                     pass.CostBuffer());
      pass.ProcessRow(pass.CostBuffer(), ws.stored.data() + row_size * y);
    }
  };
  // Rows [begin, end) in pass order, adding the stored sums of the other pass and finishing.
  auto finish = [&](SgmPass& pass, int begin, int end, int step, int worker) {
    CostWindow& window = ws.windows[worker];
    window.Start(left, right_reversed, n, local_radius, begin, step);
    uint16_t* __restrict s = ws.sums[worker].data();
    for (int y = begin; y != end; y += step) {
      pass.ProcessRow(window.Centre(), s);
      const uint16_t* __restrict other = ws.stored.data() + row_size * y;
      for (size_t i = 0; i < row_size; ++i) s[i] = static_cast<uint16_t>(s[i] + other[i]);
      finish_row(y, s, params.local_radius >= 0 ? window.Vertical() : nullptr, worker);
      if (y + step != end) window.Advance();
    }
  };

  if (WorkerCount(params.threads, 2) >= 2 && h >= 2) {
    const int mid = h / 2;
    RunWorkers(2, [&](int worker) {
      if (worker == 0) {
        store(forward, 0, mid, 1);
      } else {
        store(backward, h - 1, mid - 1, -1);
      }
    });
    RunWorkers(2, [&](int worker) {
      if (worker == 0) {
        finish(forward, mid, h, 1, 0);
      } else {
        finish(backward, mid - 1, -1, -1, 1);
      }
    });
  } else {
    store(forward, 0, h, 1);
    finish(backward, h - 1, -1, -1, 0);
  }
}

}  // namespace anthesis::vision::internal
