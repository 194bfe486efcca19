#include "vision/internal/sgm.h"

#include <algorithm>
#include <utility>

#if (defined(__AVX512F__) && defined(__AVX512BW__)) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include "vision/internal/parallel.h"

namespace anthesis::vision::internal {

namespace {

constexpr int16_t kInfinity = 0x3FFF;  // above any path cost, and safe to add P1/P2 to
#if defined(__AVX512F__) && defined(__AVX512BW__)
constexpr bool kHaveSimdSgm = true;
constexpr int kMaxSimdBlocks = 10;  // vector kernels for up to 10 x 32 disparities
constexpr int kWideLanes = 32;      // lanes of the registers above 16 disparities
#elif defined(__AVX2__)
constexpr bool kHaveSimdSgm = true;
constexpr int kMaxSimdBlocks = 20;  // AVX2 kernels for up to 20 x 16 disparities
constexpr int kWideLanes = 16;      // 256-bit registers only
#else
constexpr bool kHaveSimdSgm = false;
constexpr int kMaxSimdBlocks = 0;
constexpr int kWideLanes = 16;
#endif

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

// A row of path costs holds width + 2 pixel slots: x = -1 and x = width are all zeros with
// minimum 0 (a predecessor outside the image: the step then gives L = C whatever P1, P2 >= 0
// are), so the vector kernels' diagonal paths need no test at the row's ends.
void InitPathRow(SgmPathRow& row, int width, int lstride, int offset) {
  row.lstride = lstride;
  row.offset = offset;
  row.values.assign(static_cast<size_t>(width + 2) * lstride, kInfinity);
  std::fill(row.values.begin(), row.values.begin() + lstride, int16_t{0});
  std::fill(row.values.end() - lstride, row.values.end(), int16_t{0});
  row.minima.assign(static_cast<size_t>(width + 2), 0);
}

inline int16_t* PathAt(SgmPathRow& row, int x) {
  return row.values.data() + static_cast<ptrdiff_t>(x + 1) * row.lstride + row.offset;
}

inline int16_t* MinAt(SgmPathRow& row, int x) { return row.minima.data() + (x + 1); }

// The vector kernels' row of the three paths from the previous row: per pixel a slot of three
// padded vectors of `lstride` (vertical, x - 1 diagonal, x + 1 diagonal; each starting at
// `offset`) and four minima (the fourth unused); slots x = -1 and x = width all zeros.
constexpr int kAcrossPaths = 3;
constexpr int kAcrossMinima = 4;
void InitAcrossRow(SgmPathRow& row, int width, int lstride, int offset) {
  const size_t slot = static_cast<size_t>(kAcrossPaths) * lstride;
  row.lstride = lstride;
  row.offset = offset;
  row.values.assign((width + 2) * slot, kInfinity);
  std::fill(row.values.begin(), row.values.begin() + slot, int16_t{0});
  std::fill(row.values.end() - slot, row.values.end(), int16_t{0});
  row.minima.assign(static_cast<size_t>(width + 2) * kAcrossMinima, 0);
}

#if (defined(__AVX512F__) && defined(__AVX512BW__)) || defined(__AVX2__)

// The 256-bit operations of both 16-lane register types below (AVX-512VL's Ymm and plain
// AVX2's Avx2); they differ only in their lane masks and lane shifts.
struct Reg256 {
  using V = __m256i;
  static constexpr int kLanes = 16;
  static V Set1(int16_t v) { return _mm256_set1_epi16(v); }
  static V Zero() { return _mm256_setzero_si256(); }
  static V Load(const int16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
  static V Load(const uint16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
  static void Store(int16_t* p, V v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v); }
  static void Store(uint16_t* p, V v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v); }
  static V LoadCosts(const uint8_t* p) { return _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))); }
  static V Add(V a, V b) { return _mm256_add_epi16(a, b); }
  static V Sub(V a, V b) { return _mm256_sub_epi16(a, b); }
  static V Min(V a, V b) { return _mm256_min_epi16(a, b); }
  static V MinU(V a, V b) { return _mm256_min_epu16(a, b); }
  // The minimum of the lanes (all in 0 .. kInfinity) in lane 0 of the result.
  static __m128i MinLanes(V m) {
    return _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1)));
  }
  // Lane 0 of q in every lane (stays in the vector unit: no round trip through a scalar register).
  static V Broadcast(__m128i q) { return _mm256_broadcastw_epi16(q); }
  static V Broadcast(const int16_t* p) { return _mm256_set1_epi16(*p); }
};

#endif

#if defined(__AVX512F__) && defined(__AVX512BW__)

// The two register widths of the vector kernels: 512 bits (32 disparities per register) and,
// for up to 16 disparities, 256 bits (AVX-512VL), which does not waste half of every register
// and of the cost rows on a small range.
struct Zmm {
  using V = __m512i;
  using Mask = __mmask32;
  static constexpr int kLanes = 32;
  static V Set1(int16_t v) { return _mm512_set1_epi16(v); }
  static V Zero() { return _mm512_setzero_si512(); }
  static V Load(const int16_t* p) { return _mm512_loadu_si512(p); }
  static V Load(const uint16_t* p) { return _mm512_loadu_si512(p); }
  static void Store(int16_t* p, V v) { _mm512_storeu_si512(p, v); }
  static void Store(uint16_t* p, V v) { _mm512_storeu_si512(p, v); }
  static V LoadCosts(const uint8_t* p) { return _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p))); }
  static V Add(V a, V b) { return _mm512_add_epi16(a, b); }
  static V Sub(V a, V b) { return _mm512_sub_epi16(a, b); }
  static V Min(V a, V b) { return _mm512_min_epi16(a, b); }
  static V MinU(V a, V b) { return _mm512_min_epu16(a, b); }
  static V Blend(Mask m, V a, V b) { return _mm512_mask_blend_epi16(m, a, b); }
  static V Permute(V a, V index, V b) { return _mm512_permutex2var_epi16(a, index, b); }
  // The minimum of the lanes (all in 0 .. kInfinity) in lane 0 of the result.
  static __m128i MinLanes(V m) {
    const __m256i h = _mm256_min_epu16(_mm512_castsi512_si256(m), _mm512_extracti64x4_epi64(m, 1));
    return _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1)));
  }
  static V Broadcast(__m128i q) { return _mm512_broadcastw_epi16(q); }
  static V Broadcast(const int16_t* p) { return _mm512_set1_epi16(*p); }
};

struct Ymm : Reg256 {
  using Mask = __mmask16;
  static V Blend(Mask m, V a, V b) { return _mm256_mask_blend_epi16(m, a, b); }
  static V Permute(V a, V index, V b) { return _mm256_permutex2var_epi16(a, index, b); }
};

#elif defined(__AVX2__)

// AVX2 only (no AVX-512 on the CPU, e.g. AMD Zen 2/3): 16 path costs per 256-bit register,
// lane masks as vectors (blendv) and the one-lane shifts across blocks by alignr over the
// neighbouring register's halves instead of AVX-512's two-source permute. Same arithmetic as
// the portable loops (16-bit adds and minima), so the same sums.
struct Avx2 : Reg256 {
  using Mask = __m256i;
  // All ones in the lanes below `tail`.
  static Mask TailMask(int tail) {
    return _mm256_cmpgt_epi16(_mm256_set1_epi16(static_cast<int16_t>(tail)),
                              _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
  }
  // b where the mask is set, else a (as AVX-512's mask blend).
  static V Blend(Mask m, V a, V b) { return _mm256_blendv_epi8(a, b, m); }
  // Lane i takes a[i - 1], lane 0 takes before[15].
  static V ShiftLeft(V a, V before) { return _mm256_alignr_epi8(a, _mm256_permute2x128_si256(before, a, 0x21), 14); }
  // Lane i takes a[i + 1], lane 15 takes after[0].
  static V ShiftRight(V a, V after) { return _mm256_alignr_epi8(_mm256_permute2x128_si256(a, after, 0x21), a, 2); }
};

#endif

#if (defined(__AVX512F__) && defined(__AVX512BW__)) || defined(__AVX2__)

// Vector version for up to S::kLanes * kBlocks disparities: S::kLanes path costs per register,
// the along-the-row path kept in registers (reloading it would stall on store forwarding every
// pixel), lanes beyond n held at infinity so the disparity range stays exact (kPartial: n is
// not a multiple of S::kLanes, so the last block has such lanes; otherwise nothing to hold).
// The minima stay vectors: each path's minimum is reduced to lane 0 by minpos and broadcast
// back (or stored as 16 bits for the next row and broadcast from memory there), never moved
// through a scalar register, and the jump term min + P2 is a vector add.
template <typename S, int kBlocks, bool kPartial>
class SimdRow {
 public:
  using V = typename S::V;
  static constexpr int kLanes = S::kLanes;

  SimdRow(int n, int p1) : p1_(S::Set1(static_cast<int16_t>(p1))), inf_(S::Set1(kInfinity)) {
    const int tail = n - kLanes * (kBlocks - 1);
    if constexpr (requires { S::TailMask(tail); }) {
      tail_ = S::TailMask(tail);
    } else {
      tail_ = static_cast<typename S::Mask>(tail >= kLanes ? ~0u : ((1u << tail) - 1u));
    }
    alignas(64) int16_t left[kLanes];
    alignas(64) int16_t right[kLanes];
    for (int i = 0; i < kLanes; ++i) {
      left[i] = static_cast<int16_t>(i == 0 ? kLanes + kLanes - 1 : i - 1);  // lane i takes lane i - 1
      right[i] = static_cast<int16_t>(i == kLanes - 1 ? kLanes + 0 : i + 1);  // lane i takes lane i + 1
    }
    shift_left_ = S::Load(left);
    shift_right_ = S::Load(right);
  }

  // v = C + min(P, min(L, R) + P1, min_prev + P2) - min_prev, lanes >= n at infinity.
  V Step(V c, V p, V l, V r, V prev_min, V jump, int block) const {
    const V t = S::Add(S::Min(l, r), p1_);
    const V best = S::Min(S::Min(p, jump), t);
    const V v = S::Add(S::Sub(best, prev_min), c);
    if constexpr (kPartial) {
      return block == kBlocks - 1 ? S::Blend(tail_, inf_, v) : v;
    } else {
      return v;
    }
  }

  // A path whose predecessor is in memory (previous row; its minimum at *prev_min_at, the
  // step's P2 at *p2_at): writes cur, adds into sums, stores min(cur) at *min_at.
  void FromMemory(const V* c, const int16_t* prev, const int16_t* prev_min_at, const int16_t* p2_at, int16_t* cur,
                  int16_t* min_at, V* sums) const {
    const V prev_min = S::Broadcast(prev_min_at);
    const V jump = S::Add(prev_min, S::Broadcast(p2_at));  // 16-bit wrap-around, as the scalar sum
    V m = inf_;
#pragma GCC unroll 20
    for (int b = 0; b < kBlocks; ++b) {
      const int16_t* q = prev + kLanes * b;
      const V v = Step(c[b], S::Load(q), S::Load(q - 1), S::Load(q + 1), prev_min, jump, b);
      S::Store(cur + kLanes * b, v);
      sums[b] = S::Add(sums[b], v);
      m = b == 0 ? v : S::MinU(m, v);
    }
    *min_at = static_cast<int16_t>(_mm_extract_epi16(S::MinLanes(m), 0));
  }

  // The along-the-row path: h and h_min (broadcast) hold the previous pixel's costs and
  // minimum and become this pixel's; p2 = this step's P2 (broadcast).
  void InRegisters(const V* c, V* h, V& h_min, V p2, V* sums) const {
    const V prev_min = h_min;
    const V jump = S::Add(prev_min, p2);
    V next[kBlocks];
    V m = inf_;
#pragma GCC unroll 20
    for (int b = 0; b < kBlocks; ++b) {
      const V l = ShiftLeft(h[b], b == 0 ? inf_ : h[b - 1]);
      const V r = ShiftRight(h[b], b == kBlocks - 1 ? inf_ : h[b + 1]);
      next[b] = Step(c[b], h[b], l, r, prev_min, jump, b);
      sums[b] = next[b];  // the first path of the pixel
      m = b == 0 ? next[b] : S::MinU(m, next[b]);
    }
#pragma GCC unroll 20
    for (int b = 0; b < kBlocks; ++b) h[b] = next[b];
    h_min = S::Broadcast(S::MinLanes(m));
  }

 private:
  // Lane i takes a[i - 1] (lane 0: before's last) / a[i + 1] (the last lane: after's first).
  V ShiftLeft(V a, V before) const {
    if constexpr (requires { S::ShiftLeft(a, before); }) {
      return S::ShiftLeft(a, before);
    } else {
      return S::Permute(a, shift_left_, before);
    }
  }
  V ShiftRight(V a, V after) const {
    if constexpr (requires { S::ShiftRight(a, after); }) {
      return S::ShiftRight(a, after);
    } else {
      return S::Permute(a, shift_right_, after);
    }
  }

  V p1_;
  V inf_;
  V shift_left_;
  V shift_right_;
  typename S::Mask tail_{};
};

#endif

// One aggregation pass over the rows in order (forward: top to bottom, pixels left to right;
// backward: bottom to top, right to left). Its buffers hold the previous row between calls.
class SgmPass {
 public:
  SgmPass(int width, const SgmParams& params, bool forward, SgmPassBuffers& buffers)
      : width_(width), params_(params), forward_(forward), b_(buffers) {
    const int n = params.num_disparities;
    stride_ = CostStride(n);
    lanes_ = n <= 16 ? 16 : kWideLanes;  // the vector kernels' register width, in 16-bit lanes
    blocks_ = (n + lanes_ - 1) / lanes_;
    // Up to 320 disparities (a binocular head's whole working range) in vectors.
    const bool vector_layout = kHaveSimdSgm && blocks_ <= kMaxSimdBlocks && !params.portable;
    const int lstride = vector_layout ? lanes_ * (blocks_ + 1) : RoundUp(n + 2, 16);
    const int offset = vector_layout ? lanes_ / 2 : 1;
    if (vector_layout) {
      // The first row's predecessors: zero slots around the one its pixels all read (step 0).
      const int slot = kAcrossPaths * lstride;
      b_.zero.assign(static_cast<size_t>(4) * slot, 0);
      zero_offset_ = slot + offset;
      for (int k = 0; k < 2; ++k) InitAcrossRow(b_.across[k], width, lstride, offset);
      b_.step_index.assign(static_cast<size_t>(4) * width, 0);
      b_.step_p2.assign(static_cast<size_t>(kAcrossMinima) * width, 0);
    } else {
      b_.zero.assign(static_cast<size_t>(lstride), 0);
      zero_offset_ = offset;
      InitPathRow(b_.horizontal[0], 1, lstride, offset);
      InitPathRow(b_.horizontal[1], 1, lstride, offset);
      for (int k = 0; k < 2; ++k) {
        InitPathRow(b_.vertical[k], width, lstride, offset);
        if (params.paths == 8) {
          InitPathRow(b_.diagonal_minus[k], width, lstride, offset);
          InitPathRow(b_.diagonal_plus[k], width, lstride, offset);
        }
      }
    }
    for (int g = 0; g < 256; ++g) {
      const double scale = params.p2_intensity_scale;
      const int p2 = scale > 0 && params.gray != nullptr ? static_cast<int>(std::lround(params.p2 / (1.0 + g / scale)))
                                                          : params.p2;
      p2_lut_[g] = static_cast<int16_t>(std::max(p2, std::min(params.p1 + 1, params.p2)));
    }
  }

  // Aggregates row y (rows must come in pass order) from its costs c[x * stride + d] into
  // sums[x * stride + d], plus add[x * stride + d] when `add` is given.
  void ProcessRow(int y, const uint8_t* costs, uint16_t* sums, const uint16_t* add) {
    SetIntensityRows(y);
#if defined(__AVX512F__) && defined(__AVX512BW__)
    if (!params_.portable && lanes_ == 16) return Dispatch<Ymm, 1>(params_.num_disparities != 16, costs, sums, add);
    if (!params_.portable && ProcessRowSimdBlocks<Zmm>(kSimdBlockCounts, costs, sums, add)) return;
#elif defined(__AVX2__)
    if (!params_.portable && ProcessRowSimdBlocks<Avx2>(kSimdBlockCounts, costs, sums, add)) return;
#endif
    ProcessRowPortable(costs, sums, add);
  }

 private:
  // The P2 for the step from neighbour (grey level a) to this pixel (grey level b).
  int16_t P2(const uint8_t* row_a, int xa, const uint8_t* row_b, int xb) const {
    if (row_a == nullptr) return p2_lut_[0];
    return p2_lut_[std::abs(static_cast<int>(row_a[xa]) - static_cast<int>(row_b[xb]))];
  }

  void SetIntensityRows(int y) {
    if (params_.gray == nullptr || params_.p2_intensity_scale <= 0) {
      gray_row_ = nullptr;
      gray_prev_ = nullptr;
      return;
    }
    gray_row_ = params_.gray + static_cast<size_t>(y) * width_;
    const int prev_y = forward_ ? y - 1 : y + 1;
    gray_prev_ = row_count_ == 0 ? gray_row_ : params_.gray + static_cast<size_t>(prev_y) * width_;
  }

  void ProcessRowPortable(const uint8_t* costs, uint16_t* sums, const uint16_t* add) {
    const int w = width_;
    const int n = params_.num_disparities;
    const int p1 = params_.p1;
    const int prev = row_count_ % 2;
    const int cur = 1 - prev;
    const bool first_row = row_count_ == 0;
    const int16_t* zero = b_.zero.data() + zero_offset_;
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
      const int x_before = forward_ ? x - 1 : x + 1;
      *MinAt(h_cur, 0) = PathStep<true>(c, i == 0 ? zero : PathAt(h_prev, 0), i == 0 ? 0 : *MinAt(h_prev, 0), n,
                                       p1, i == 0 ? 0 : P2(gray_row_, x_before, gray_row_, x), PathAt(h_cur, 0), s);
      // Across rows: from the same column of the previous row.
      *MinAt(vertical[cur], x) =
          PathStep<false>(c, first_row ? zero : PathAt(vertical[prev], x), first_row ? 0 : *MinAt(vertical[prev], x),
                          n, p1, P2(gray_prev_, x, gray_row_, x), PathAt(vertical[cur], x), s);
      if (eight) {
        const bool has_minus = !first_row && x > 0;
        const bool has_plus = !first_row && x + 1 < w;
        *MinAt(dminus[cur], x) =
            PathStep<false>(c, has_minus ? PathAt(dminus[prev], x - 1) : zero,
                            has_minus ? *MinAt(dminus[prev], x - 1) : 0, n, p1,
                            has_minus ? P2(gray_prev_, x - 1, gray_row_, x) : 0, PathAt(dminus[cur], x), s);
        *MinAt(dplus[cur], x) =
            PathStep<false>(c, has_plus ? PathAt(dplus[prev], x + 1) : zero,
                            has_plus ? *MinAt(dplus[prev], x + 1) : 0, n, p1,
                            has_plus ? P2(gray_prev_, x + 1, gray_row_, x) : 0, PathAt(dplus[cur], x), s);
      }
      if (add != nullptr) {
        const uint16_t* __restrict o = add + static_cast<size_t>(x) * stride_;
        for (int d = 0; d < n; ++d) s[d] = static_cast<uint16_t>(s[d] + o[d]);
      }
    }
    ++row_count_;
  }

#if (defined(__AVX512F__) && defined(__AVX512BW__)) || defined(__AVX2__)
  // 0 .. kMaxSimdBlocks - 1: the block counts (kB + 1) the vector kernels are instantiated for.
  static constexpr std::make_integer_sequence<int, kMaxSimdBlocks> kSimdBlockCounts{};

  // The vector kernel for exactly blocks_ blocks; false when blocks_ is beyond them.
  template <typename S, int... kB>
  bool ProcessRowSimdBlocks(std::integer_sequence<int, kB...>, const uint8_t* costs, uint16_t* sums,
                            const uint16_t* add) {
    const bool partial = params_.num_disparities % S::kLanes != 0;
    return ((blocks_ == kB + 1 && (Dispatch<S, kB + 1>(partial, costs, sums, add), true)) || ...);
  }

  template <typename S, int kBlocks>
  void Dispatch(bool partial, const uint8_t* costs, uint16_t* sums, const uint16_t* add) {
    if (partial) {
      ProcessRowSimd<S, kBlocks, true>(costs, sums, add);
    } else {
      ProcessRowSimd<S, kBlocks, false>(costs, sums, add);
    }
  }

  // The P2 of every pixel's steps in this row, for the vector kernels (as the portable loop's
  // P2() calls; 0 where the predecessor is outside the image): step_p2[4 * x + k] for the
  // along-the-row (k = 0), vertical (1), x - 1 diagonal (2) and x + 1 diagonal (3) steps.
  // With a constant P2 the rows after the first are all alike and filled once.
  void FillStepPenalties() {
    const int w = width_;
    const bool first_row = row_count_ == 0;
    if (gray_row_ == nullptr && row_count_ >= 2) return;
    // First the grey-level steps |a - b| (the look-up's index; loops the compiler vectorises),
    // then the look-up, interleaving the four paths, then the steps from outside the image.
    int16_t* along = b_.step_index.data();
    int16_t* vertical = along + w;
    int16_t* minus = vertical + w;
    int16_t* plus = minus + w;
    if (gray_row_ == nullptr) {
      std::fill(along, along + 4 * w, int16_t{0});  // P2() gives p2_lut_[0] without an image
    } else {
      const uint8_t* __restrict g = gray_row_;
      const uint8_t* __restrict gp = gray_prev_;
      auto step = [](uint8_t a, uint8_t b) { return static_cast<int16_t>(a > b ? a - b : b - a); };
      const int o = forward_ ? -1 : 1;  // the previous pixel along the row
      for (int x = std::max(0, -o); x < w - std::max(0, o); ++x) along[x] = step(g[x + o], g[x]);
      for (int x = 0; x < w; ++x) vertical[x] = step(gp[x], g[x]);
      for (int x = 1; x < w; ++x) minus[x] = step(gp[x - 1], g[x]);
      for (int x = 0; x + 1 < w; ++x) plus[x] = step(gp[x + 1], g[x]);
      along[forward_ ? 0 : w - 1] = 0;  // indices for now; these steps' P2 is set to 0 below
      minus[0] = 0;
      plus[w - 1] = 0;
    }
    const int16_t* lut = p2_lut_;
    int16_t* __restrict out = b_.step_p2.data();
#pragma GCC unroll 4
    for (int x = 0; x < w; ++x) {
      out[4 * x + 0] = lut[static_cast<uint16_t>(along[x])];
      out[4 * x + 1] = lut[static_cast<uint16_t>(vertical[x])];
      out[4 * x + 2] = lut[static_cast<uint16_t>(minus[x])];
      out[4 * x + 3] = lut[static_cast<uint16_t>(plus[x])];
    }
    out[4 * (forward_ ? 0 : w - 1)] = 0;
    if (first_row) {
      for (int x = 0; x < w; ++x) out[4 * x + 2] = out[4 * x + 3] = 0;
    } else {
      out[2] = 0;
      out[4 * (w - 1) + 3] = 0;
    }
  }

  // Pointers hoisted out of the pixel loop (every buffer a local, no reloads through `this`),
  // the three paths from the previous row at constant offsets from one slot pointer; the
  // predecessors of the first row, and of the diagonals outside the image, are zero vectors
  // with minimum 0 (a step of 0 pixels on `zero` for the first row, the rows' outer zero slots
  // for the diagonals).
  template <typename S, int kBlocks, bool kPartial>
  void ProcessRowSimd(const uint8_t* costs, uint16_t* sums, const uint16_t* add) {
    using V = typename S::V;
    constexpr int kLanes = S::kLanes;
    constexpr ptrdiff_t kL = kLanes * (kBlocks + 1);  // one path's vector, padded
    constexpr ptrdiff_t kSlot = kAcrossPaths * kL;     // one pixel's three paths
    constexpr ptrdiff_t kM = kAcrossMinima;
    constexpr ptrdiff_t kOffset = kLanes / 2;
    FillStepPenalties();
    const SimdRow<S, kBlocks, kPartial> k(params_.num_disparities, params_.p1);
    const int w = width_;
    const int prev = row_count_ % 2;
    const int cur = 1 - prev;
    const bool first_row = row_count_ == 0;
    const bool eight = params_.paths == 8;
    const ptrdiff_t stride = stride_;
    const int16_t* const prev_row =
        first_row ? b_.zero.data() + zero_offset_ : b_.across[prev].values.data() + kSlot + kOffset;
    const int16_t* const prev_min = first_row ? b_.zero.data() + kM : b_.across[prev].minima.data() + kM;
    const ptrdiff_t pstep = first_row ? 0 : kSlot;  // per pixel, in the previous row
    const ptrdiff_t mstep = first_row ? 0 : kM;
    int16_t* const cur_row = b_.across[cur].values.data() + kSlot + kOffset;
    int16_t* const cur_min = b_.across[cur].minima.data() + kM;
    const int16_t* const p2 = b_.step_p2.data();
    V h[kBlocks];
    for (int b = 0; b < kBlocks; ++b) h[b] = S::Zero();  // before the first pixel: L = C
    V h_min = S::Zero();

    for (int i = 0; i < w; ++i) {
      const ptrdiff_t x = forward_ ? i : w - 1 - i;
      const uint8_t* cp = costs + x * stride;
      V c[kBlocks];
      V s[kBlocks];
#pragma GCC unroll 20
      for (int b = 0; b < kBlocks; ++b) c[b] = S::LoadCosts(cp + kLanes * b);
      const int16_t* pp = prev_row + x * pstep;
      const int16_t* pm = prev_min + x * mstep;
      int16_t* cq = cur_row + x * kSlot;
      int16_t* cm = cur_min + x * kM;
      const int16_t* q2 = p2 + x * kM;
      k.InRegisters(c, h, h_min, S::Broadcast(q2), s);
      k.FromMemory(c, pp, pm, q2 + 1, cq, cm, s);  // vertical
      if (eight) {
        k.FromMemory(c, pp - kSlot + kL, pm - kM + 1, q2 + 2, cq + kL, cm + 1, s);          // from x - 1
        k.FromMemory(c, pp + kSlot + 2 * kL, pm + kM + 2, q2 + 3, cq + 2 * kL, cm + 2, s);  // from x + 1
      }
      uint16_t* out = sums + x * stride;
      if (add != nullptr) {
        const uint16_t* o = add + x * stride;
#pragma GCC unroll 20
        for (int b = 0; b < kBlocks; ++b) s[b] = S::Add(s[b], S::Load(o + kLanes * b));
      }
#pragma GCC unroll 20
      for (int b = 0; b < kBlocks; ++b) S::Store(out + kLanes * b, s[b]);
    }
    ++row_count_;
  }
#endif

  int width_;
  SgmParams params_;
  bool forward_;
  SgmPassBuffers& b_;
  int stride_ = 0;
  int lanes_ = 32;
  int blocks_ = 0;
  int zero_offset_ = 1;
  int row_count_ = 0;
  int16_t p2_lut_[256] = {};
  const uint8_t* gray_row_ = nullptr;
  const uint8_t* gray_prev_ = nullptr;
};

// Makes `v` hold at least `size` entries, never shrinking it (the entries it keeps are stale).
template <typename T>
void GrowTo(std::vector<T>& v, size_t size) {
  if (v.size() < size) v.resize(size);
}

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
  // The buffers only grow: every entry read is written first in this call, and resizing a
  // shrunk vector back up zero-filled it again (a locator's workspace alternates between
  // stamen ROIs of a few kB and whole-range crops of ~10 MB: 4 % of a binocular pair's work).
  GrowTo(ws.stored, row_size * h);
  GrowTo(ws.sums[0], row_size);
  GrowTo(ws.sums[1], row_size);
  SgmPass forward(w, params, true, ws.forward);
  SgmPass backward(w, params, false, ws.backward);
  const int local_radius = std::max(params.local_radius, 0);
  const bool two_workers = WorkerCount(params.threads, 2) >= 2 && h >= 2;
  const int mid = two_workers ? h / 2 : h;
  // Every row's costs, computed once by the storing phase (rows before `mid` by the forward
  // pass, the rest by the backward one) and read again by the finishing phase, which used to
  // compute each row's Hamming costs a second time: 1 byte per cost, half the `stored` sums.
  GrowTo(ws.forward.costs, row_size * std::max(mid, 1));
  GrowTo(ws.backward.costs, row_size * std::max(h - mid, 1));
  auto row_costs = [&](int y) {
    return y < mid ? ws.forward.costs.data() + row_size * y : ws.backward.costs.data() + row_size * (y - mid);
  };

  // Rows [begin, end) in pass order, storing their sums.
  auto store = [&](SgmPass& pass, int begin, int end, int step) {
    for (int y = begin; y != end; y += step) {
      uint8_t* costs = row_costs(y);
      HammingCostRow(left.Row(y), right_reversed.data() + static_cast<size_t>(y) * w, w, n, stride, invalid_cost,
                     costs);
      pass.ProcessRow(y, costs, ws.stored.data() + row_size * y, nullptr);
    }
  };
  // Rows [begin, end) in pass order, adding the stored sums of the other pass and finishing;
  // with local costs, their column sums over rows y - r .. y + r (clamped to the image) slide
  // along with y.
  auto finish = [&](SgmPass& pass, int begin, int end, int step, int worker) {
    const bool local = params.local_radius >= 0;
    auto clamped_row = [&](int y) { return row_costs(std::clamp(y, 0, h - 1)); };
    std::vector<uint16_t>& vertical = ws.local[worker];
    if (local) {
      vertical.assign(row_size, 0);
      for (int k = begin - local_radius; k <= begin + local_radius; ++k) {
        const uint8_t* __restrict c = clamped_row(k);
        uint16_t* __restrict v = vertical.data();
        for (size_t i = 0; i < row_size; ++i) v[i] = static_cast<uint16_t>(v[i] + c[i]);
      }
    }
    uint16_t* __restrict s = ws.sums[worker].data();
    for (int y = begin; y != end; y += step) {
      pass.ProcessRow(y, row_costs(y), s, ws.stored.data() + row_size * y);
      finish_row(y, s, local ? vertical.data() : nullptr, worker);
      if (local && y + step != end) {
        const uint8_t* __restrict entering = clamped_row(y + step * (local_radius + 1));
        const uint8_t* __restrict leaving = clamped_row(y - step * local_radius);
        uint16_t* __restrict v = vertical.data();
        for (size_t i = 0; i < row_size; ++i) v[i] = static_cast<uint16_t>(v[i] + entering[i] - leaving[i]);
      }
    }
  };

  if (two_workers) {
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
