#include "vision/internal/stereo_kernels.h"

#include <algorithm>
#include <array>
#include <bit>
#include <limits>
#include <type_traits>

#include <opencv2/core.hpp>

#if (defined(__AVX512F__) && defined(__AVX512BW__)) || defined(__AVX2__)
#include <immintrin.h>
#endif

namespace anthesis::vision::internal {

namespace {

void HammingCostRowPortable(const uint64_t* left, const uint64_t* right_reversed, int width, int num_disparities,
                            int stride, uint8_t invalid_cost, uint8_t* costs) {
  for (int x = 0; x < width; ++x) {
    uint8_t* __restrict c = costs + static_cast<size_t>(x) * stride;
    const uint64_t l = left[x];
    const uint64_t* __restrict r = right_reversed + (width - 1 - x);  // r[d] = right[x - d]
    const int valid = std::min(x + 1, num_disparities);
    for (int d = 0; d < valid; ++d) c[d] = static_cast<uint8_t>(std::popcount(l ^ r[d]));
    for (int d = valid; d < num_disparities; ++d) c[d] = invalid_cost;
  }
}

// The byte permutation needs AVX512_VBMI (Ice Lake, Zen 4 and later).
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VBMI__)
// Eight Hamming distances per 512-bit register, narrowed to bytes: vpopcntq where the CPU has
// it (AVX512_VPOPCNTDQ), else the popcount of the XOR by a nibble look-up (vpshufb) with the
// bytes of each 64-bit lane summed by vpsadbw.
inline __m512i Popcount64(__m512i v) {
#if defined(__AVX512VPOPCNTDQ__)
  return _mm512_popcnt_epi64(v);
#else
  // Bits set in each nibble, repeated in every 128-bit lane (vpshufb looks up within lanes).
  alignas(64) static constexpr uint8_t kNibbleBits[64] = {
      0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4,
      0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
  const __m512i lut = _mm512_load_si512(kNibbleBits);
  const __m512i nibbles = _mm512_set1_epi8(0x0F);
  const __m512i lo = _mm512_shuffle_epi8(lut, _mm512_and_si512(v, nibbles));
  const __m512i hi = _mm512_shuffle_epi8(lut, _mm512_and_si512(_mm512_srli_epi16(v, 4), nibbles));
  return _mm512_sad_epu8(_mm512_add_epi8(lo, hi), _mm512_setzero_si512());
#endif
}

// The distances are narrowed to bytes eight vectors (64 disparities) at a time: vector k's
// eight counts (d = 8k + j in 64-bit lane j) are shifted into byte k of each lane, and one byte
// permutation puts the 8x8 block in disparity order for a single 64-byte store (a narrowing
// store per vector was the kernel's bottleneck).
// With `vertical`, the row replaces the previous costs in `costs` and vertical += new - old
// (a sliding window's leaving row is the one the entering row overwrites).
void HammingCostRowAvx512(const uint64_t* left, const uint64_t* right_reversed, int width,
                          int num_disparities, int stride, uint8_t invalid_cost, uint8_t* costs,
                          uint16_t* vertical = nullptr) {
  // vertical[0 .. 63] += new - old for one 64-byte block (masked to `mask`).
  auto update = [](uint16_t* v, const uint8_t* old_costs, __m512i fresh, uint64_t mask) {
    const __m512i old = _mm512_maskz_loadu_epi8(mask, old_costs);
    const __mmask32 lo_mask = static_cast<__mmask32>(mask);
    const __mmask32 hi_mask = static_cast<__mmask32>(mask >> 32);
    const __m512i lo = _mm512_sub_epi16(_mm512_cvtepu8_epi16(_mm512_castsi512_si256(fresh)),
                                        _mm512_cvtepu8_epi16(_mm512_castsi512_si256(old)));
    const __m512i hi = _mm512_sub_epi16(_mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(fresh, 1)),
                                        _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(old, 1)));
    _mm512_mask_storeu_epi16(v, lo_mask, _mm512_add_epi16(_mm512_maskz_loadu_epi16(lo_mask, v), lo));
    _mm512_mask_storeu_epi16(v + 32, hi_mask, _mm512_add_epi16(_mm512_maskz_loadu_epi16(hi_mask, v + 32), hi));
  };
  alignas(64) static constexpr auto kTranspose = [] {
    std::array<uint8_t, 64> t{};
    for (int p = 0; p < 64; ++p) t[p] = static_cast<uint8_t>(8 * (p % 8) + p / 8);
    return t;
  }();
  const __m512i transpose = _mm512_load_si512(kTranspose.data());
  for (int x = 0; x < width; ++x) {
    uint8_t* c = costs + static_cast<size_t>(x) * stride;
    uint16_t* v = vertical == nullptr ? nullptr : vertical + static_cast<size_t>(x) * stride;
    const __m512i l = _mm512_set1_epi64(static_cast<long long>(left[x]));
    const uint64_t* r = right_reversed + (width - 1 - x);  // r[d] = right[x - d]
    const int valid = std::min(x + 1, num_disparities);  // d > x: no right pixel (left border)
    int d0 = 0;
    for (; d0 + 64 <= valid; d0 += 64) {
      // Unrolled: the counts of d0 + 8k .. d0 + 8k + 7 into byte k of the lanes.
      const uint64_t* q = r + d0;
      __m512i packed = Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q), l));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 8), l)), 8));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 16), l)), 16));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 24), l)), 24));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 32), l)), 32));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 40), l)), 40));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 48), l)), 48));
      packed = _mm512_or_si512(packed, _mm512_slli_epi64(Popcount64(_mm512_xor_si512(_mm512_loadu_si512(q + 56), l)), 56));
      const __m512i ordered = _mm512_permutexvar_epi8(transpose, packed);
      if (v != nullptr) update(v + d0, c + d0, ordered, ~uint64_t{0});
      _mm512_storeu_si512(c + d0, ordered);
    }
    if (d0 < valid) {
      // The last 1..63 disparities, lanes beyond them masked off.
      const int count = valid - d0;
      __m512i packed = _mm512_setzero_si512();
      for (int k = 0; 8 * k < count; ++k) {
        const int lanes = std::min(8, count - 8 * k);
        const __mmask8 m = static_cast<__mmask8>(lanes == 8 ? 0xFF : (1u << lanes) - 1u);
        const __m512i v = _mm512_maskz_mov_epi64(m, Popcount64(_mm512_xor_si512(_mm512_maskz_loadu_epi64(m, r + d0 + 8 * k), l)));
        packed = _mm512_or_si512(packed, _mm512_sllv_epi64(v, _mm512_set1_epi64(8 * k)));
      }
      const __m512i ordered = _mm512_permutexvar_epi8(transpose, packed);
      const uint64_t mask = (uint64_t{1} << count) - 1u;
      if (v != nullptr) update(v + d0, c + d0, ordered, mask);
      _mm512_mask_storeu_epi8(c + d0, mask, ordered);
    }
    // No right pixel: the same cost in every row, so the window's sum does not change.
    for (int d = valid; d < num_disparities; ++d) c[d] = invalid_cost;
  }
}
#endif

// AVX2 without the AVX-512 kernel above (no vpopcntq, no byte permutation): the right row's
// descriptors are split into 16 nibble planes (plane k holds bits 4k .. 4k + 3 of each
// descriptor, one byte each), so 32 consecutive disparities of one plane are one load, and the
// distances of 32 disparities are the sum of 16 look-ups (vpshufb) of popcount(right nibble ^
// left nibble): bytes already in disparity order, nothing to narrow or reorder.
#if defined(__AVX2__) && !(defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VBMI__))
constexpr int kNibbles = 16;
constexpr int kPlanePadding = 32;  // zero bytes after each plane: a 32-lane load stays inside

// Bits set in each nibble value, in both 128-bit lanes (vpshufb looks up within lanes).
inline __m256i NibbleBitsLut() {
  return _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4,  //
                          0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
}

// planes[k * plane_stride + i] = nibble k of bits[i], then zero bytes up to the stride.
// Byte g of every descriptor once, then its two nibbles (half the narrowing of a pass per
// nibble).
void NibblePlanes(const uint64_t* bits, int width, int plane_stride, uint8_t* planes) {
  // 16 descriptors at a time: their 16 x 8 bytes transposed into 8 byte planes by four rounds
  // of interleaves (bytes, bytes, 32- and 64-bit words), then each byte split into its nibbles.
  const __m128i low = _mm_set1_epi8(0x0F);
  int start = 0;
  for (; start + 16 <= width; start += 16) {
    __m128i q[8];  // descriptors start + 2j, start + 2j + 1
    for (int j = 0; j < 8; ++j) q[j] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(bits + start + 2 * j));
    // Bytes 0-3 (a) and 4-7 (b) of descriptors 4p .. 4p + 3, byte by byte in descriptor order.
    __m128i a[4];
    __m128i b[4];
    for (int p = 0; p < 4; ++p) {
      const __m128i even = _mm_unpacklo_epi8(q[2 * p], q[2 * p + 1]);  // descriptors 4p, 4p + 2
      const __m128i odd = _mm_unpackhi_epi8(q[2 * p], q[2 * p + 1]);   // descriptors 4p + 1, 4p + 3
      a[p] = _mm_unpacklo_epi8(even, odd);
      b[p] = _mm_unpackhi_epi8(even, odd);
    }
    __m128i bytes[8];  // byte g of the 16 descriptors
    for (int half = 0; half < 2; ++half) {
      const __m128i* v = half == 0 ? a : b;
      const __m128i lo01 = _mm_unpacklo_epi32(v[0], v[1]);  // bytes 0, 1 (of 4 half + ...) of 0-7
      const __m128i hi01 = _mm_unpackhi_epi32(v[0], v[1]);  // bytes 2, 3 of 0-7
      const __m128i lo23 = _mm_unpacklo_epi32(v[2], v[3]);  // of 8-15
      const __m128i hi23 = _mm_unpackhi_epi32(v[2], v[3]);
      bytes[4 * half] = _mm_unpacklo_epi64(lo01, lo23);
      bytes[4 * half + 1] = _mm_unpackhi_epi64(lo01, lo23);
      bytes[4 * half + 2] = _mm_unpacklo_epi64(hi01, hi23);
      bytes[4 * half + 3] = _mm_unpackhi_epi64(hi01, hi23);
    }
    for (int g = 0; g < kNibbles / 2; ++g) {
      uint8_t* lo = planes + static_cast<size_t>(2 * g) * plane_stride + start;
      _mm_storeu_si128(reinterpret_cast<__m128i*>(lo), _mm_and_si128(bytes[g], low));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(lo + plane_stride), _mm_and_si128(_mm_srli_epi16(bytes[g], 4), low));
    }
  }
  for (int g = 0; g < kNibbles / 2; ++g) {
    uint8_t* __restrict lo = planes + static_cast<size_t>(2 * g) * plane_stride;
    uint8_t* __restrict hi = lo + plane_stride;
    const int shift = 8 * g;
    for (int i = start; i < width; ++i) {
      const auto byte = static_cast<uint8_t>(bits[i] >> shift);
      lo[i] = byte & 0x0F;
      hi[i] = static_cast<uint8_t>(byte >> 4);
    }
    std::fill(lo + width, lo + std::min(plane_stride, width + kPlanePadding), uint8_t{0});
    std::fill(hi + width, hi + std::min(plane_stride, width + kPlanePadding), uint8_t{0});
  }
}

// The 16 nibbles of each descriptor, nibble k repeated in the four bytes of entry k (a 32-bit
// broadcast from memory is a plain load; a byte broadcast also takes a shuffle).
void NibbleBroadcasts(const uint64_t* bits, int count, uint32_t* table) {
  const __m128i low = _mm_set1_epi8(0x0F);
  const __m256i expand_lo =
      _mm256_setr_epi8(0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 6, 6, 6, 6, 7, 7, 7, 7);
  const __m256i expand_hi = _mm256_add_epi8(expand_lo, _mm256_set1_epi8(8));
  for (int i = 0; i < count; ++i) {
    const __m128i q = _mm_cvtsi64_si128(static_cast<long long>(bits[i]));
    // Byte k = nibble k: the low nibble of byte g at 2g, its high nibble at 2g + 1.
    const __m128i nibbles = _mm_unpacklo_epi8(_mm_and_si128(q, low), _mm_and_si128(_mm_srli_epi16(q, 4), low));
    const __m256i both = _mm256_broadcastsi128_si256(nibbles);
    _mm256_store_si256(reinterpret_cast<__m256i*>(table + 16 * i), _mm256_shuffle_epi8(both, expand_lo));
    _mm256_store_si256(reinterpret_cast<__m256i*>(table + 16 * i + 8), _mm256_shuffle_epi8(both, expand_hi));
  }
}

// The 256- and 128-bit operations of the row kernel on byte lanes (32 or 16 disparities).
template <int kLanes>
struct ByteLanes;

template <>
struct ByteLanes<32> {
  using V = __m256i;
  // Distances of 32 disparities: r points at the planes' entry of right pixel x - d0,
  // nibbles at the left pixel's 16 broadcast entries.
  template <int kPlaneStride>
  static V Hamming(const uint8_t* r, int plane_stride, const uint32_t* nibbles) {
    const int ps = kPlaneStride > 0 ? kPlaneStride : plane_stride;
    const V lut = NibbleBitsLut();
    V even = _mm256_setzero_si256();
    V odd = _mm256_setzero_si256();
    for (int k = 0; k < kNibbles; k += 2) {
      const V a = _mm256_loadu_si256(reinterpret_cast<const V*>(r + static_cast<size_t>(k) * ps));
      const V b = _mm256_loadu_si256(reinterpret_cast<const V*>(r + static_cast<size_t>(k + 1) * ps));
      const V la = _mm256_set1_epi32(static_cast<int>(nibbles[k]));
      const V lb = _mm256_set1_epi32(static_cast<int>(nibbles[k + 1]));
      even = _mm256_add_epi8(even, _mm256_shuffle_epi8(lut, _mm256_xor_si256(a, la)));
      odd = _mm256_add_epi8(odd, _mm256_shuffle_epi8(lut, _mm256_xor_si256(b, lb)));
    }
    return _mm256_add_epi8(even, odd);
  }
  static V Load(const uint8_t* p) { return _mm256_loadu_si256(reinterpret_cast<const V*>(p)); }
  static void Store(uint8_t* p, V v) { _mm256_storeu_si256(reinterpret_cast<V*>(p), v); }
  static V Set1(int v) { return _mm256_set1_epi8(static_cast<char>(v)); }
  static V Iota() {
    return _mm256_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,  //
                            16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31);
  }
  static V Less(V a, V b) { return _mm256_cmpgt_epi8(b, a); }  // a < b (signed bytes)
  static V Select(V mask, V if_set, V if_clear) { return _mm256_blendv_epi8(if_clear, if_set, mask); }
  // vertical[0 .. 31] += fresh - old, the byte differences sign-extended to 16 bits.
  static void AddDiff(uint16_t* vertical, V fresh, V old) {
    const V diff = _mm256_sub_epi8(fresh, old);
    __m256i* p = reinterpret_cast<__m256i*>(vertical);
    _mm256_storeu_si256(p, _mm256_add_epi16(_mm256_loadu_si256(p), _mm256_cvtepi8_epi16(_mm256_castsi256_si128(diff))));
    _mm256_storeu_si256(p + 1, _mm256_add_epi16(_mm256_loadu_si256(p + 1),
                                                _mm256_cvtepi8_epi16(_mm256_extracti128_si256(diff, 1))));
  }
};

template <>
struct ByteLanes<16> {
  using V = __m128i;
  template <int kPlaneStride>
  static V Hamming(const uint8_t* r, int plane_stride, const uint32_t* nibbles) {
    const int ps = kPlaneStride > 0 ? kPlaneStride : plane_stride;
    const V lut = _mm256_castsi256_si128(NibbleBitsLut());
    V even = _mm_setzero_si128();
    V odd = _mm_setzero_si128();
    for (int k = 0; k < kNibbles; k += 2) {
      const V a = _mm_loadu_si128(reinterpret_cast<const V*>(r + static_cast<size_t>(k) * ps));
      const V b = _mm_loadu_si128(reinterpret_cast<const V*>(r + static_cast<size_t>(k + 1) * ps));
      const V la = _mm_set1_epi32(static_cast<int>(nibbles[k]));
      const V lb = _mm_set1_epi32(static_cast<int>(nibbles[k + 1]));
      even = _mm_add_epi8(even, _mm_shuffle_epi8(lut, _mm_xor_si128(a, la)));
      odd = _mm_add_epi8(odd, _mm_shuffle_epi8(lut, _mm_xor_si128(b, lb)));
    }
    return _mm_add_epi8(even, odd);
  }
  static V Load(const uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const V*>(p)); }
  static void Store(uint8_t* p, V v) { _mm_storeu_si128(reinterpret_cast<V*>(p), v); }
  static V Set1(int v) { return _mm_set1_epi8(static_cast<char>(v)); }
  static V Iota() { return _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15); }
  static V Less(V a, V b) { return _mm_cmpgt_epi8(b, a); }
  static V Select(V mask, V if_set, V if_clear) { return _mm_blendv_epi8(if_clear, if_set, mask); }
  static void AddDiff(uint16_t* vertical, V fresh, V old) {
    __m256i* p = reinterpret_cast<__m256i*>(vertical);
    _mm256_storeu_si256(p, _mm256_add_epi16(_mm256_loadu_si256(p), _mm256_cvtepi8_epi16(_mm_sub_epi8(fresh, old))));
  }
};

// One block of kLanes disparities d0 .. d0 + kLanes - 1 of one pixel (valid and n counted from
// d0): lanes below `valid` get their distance, lanes from there to n the invalid cost, lanes
// from n on keep what `c` holds. With `vertical`: vertical += new - old over the block (the
// entries below n of `c` hold a row's costs, <= 64, so new - old fits a signed byte; the kept
// lanes add 0).
template <int kLanes, int kPlaneStride>
inline void HammingBlock(const uint8_t* r, int plane_stride, const uint32_t* nibbles, int valid, int n,
                         uint8_t invalid_cost, uint8_t* c, uint16_t* vertical) {
  using B = ByteLanes<kLanes>;
  using V = typename B::V;
  const V invalid = B::Set1(invalid_cost);
  // A block wholly left of the right image (d0 > x) is all invalid: nothing to look up (its
  // planes' entries would lie beyond the padding).
  V fresh = valid > 0 ? B::template Hamming<kPlaneStride>(r, plane_stride, nibbles) : invalid;
  const bool full = valid >= kLanes;  // then n >= kLanes too
  if (full && vertical == nullptr) {
    B::Store(c, fresh);
    return;
  }
  const V old = B::Load(c);
  if (!full) {
    const V iota = B::Iota();
    fresh = B::Select(B::Less(iota, B::Set1(std::clamp(valid, 0, kLanes))), fresh, invalid);
    fresh = B::Select(B::Less(iota, B::Set1(std::min(n, kLanes))), fresh, old);
  }
  if (vertical != nullptr) B::AddDiff(vertical, fresh, old);
  B::Store(c, fresh);
}

// kBlocks whole blocks of 32 disparities (all below n, all with a right pixel) at once, so each
// left nibble's broadcast is loaded once for all of them rather than once per block (a third
// fewer loads). Forced inline: as a call per pixel it measured about a tenth slower. kUpdate:
// `vertical` is given (a constant, so the row kernel's pixel loop carries no null test).
template <int kBlocks, int kPlaneStride, bool kUpdate>
[[gnu::always_inline]] inline void HammingFullBlocks(const uint8_t* r, int plane_stride, const uint32_t* nibbles,
                                                     uint8_t* c, uint16_t* vertical) {
  const int ps = kPlaneStride > 0 ? kPlaneStride : plane_stride;
  const __m256i lut = NibbleBitsLut();
  // Nibble k's 32 look-ups of block b.
  auto look_up = [&](int k, int b) {
    const __m256i l = _mm256_set1_epi32(static_cast<int>(nibbles[k]));
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(r + static_cast<size_t>(k) * ps + 32 * b));
    return _mm256_shuffle_epi8(lut, _mm256_xor_si256(a, l));
  };
  __m256i acc[kBlocks];
  for (int b = 0; b < kBlocks; ++b) acc[b] = look_up(0, b);  // the sums start at nibble 0's
#pragma GCC unroll 16
  for (int k = 1; k < kNibbles; ++k) {
    for (int b = 0; b < kBlocks; ++b) {
      const __m256i looked_up = look_up(k, b);
      // The sums stay running sums in registers, added in place: left to GCC, it regrouped
      // the 16 adds of a block and spilled its 15 looked-up vectors to the stack, and with an
      // empty asm statement holding each sum it copied the sums between registers (a sixth of
      // the kernel's instructions). (AVX2 here, so the VEX form.)
      __asm__("vpaddb %1, %0, %0" : "+x"(acc[b]) : "x"(looked_up));
    }
  }
  for (int b = 0; b < kBlocks; ++b) {
    if constexpr (kUpdate) ByteLanes<32>::AddDiff(vertical + 32 * b, acc[b], ByteLanes<32>::Load(c + 32 * b));
    ByteLanes<32>::Store(c + 32 * b, acc[b]);
  }
}

// The first `blocks` whole blocks of 32 disparities, up to four at a time.
template <int kPlaneStride, bool kUpdate>
[[gnu::always_inline]] inline void HammingFullBlocks(int blocks, const uint8_t* r, int plane_stride,
                                                     const uint32_t* nibbles, uint8_t* c, uint16_t* vertical) {
  int b = 0;
  for (; b + 4 <= blocks; b += 4) {
    HammingFullBlocks<4, kPlaneStride, kUpdate>(r + 32 * b, plane_stride, nibbles, c + 32 * b,
                                                kUpdate ? vertical + 32 * b : nullptr);
  }
  uint16_t* v = kUpdate ? vertical + 32 * b : nullptr;
  switch (blocks - b) {
    case 1: return HammingFullBlocks<1, kPlaneStride, kUpdate>(r + 32 * b, plane_stride, nibbles, c + 32 * b, v);
    case 2: return HammingFullBlocks<2, kPlaneStride, kUpdate>(r + 32 * b, plane_stride, nibbles, c + 32 * b, v);
    case 3: return HammingFullBlocks<3, kPlaneStride, kUpdate>(r + 32 * b, plane_stride, nibbles, c + 32 * b, v);
    default: return;
  }
}

// kPlaneStride > 0: the planes' stride as a constant (rows up to kPlaneStride - kPlanePadding
// wide), so the 16 plane offsets are displacements of one address rather than 16 registers
// (which the compiler spilled); 0: width + kPlanePadding. kFullBlocks > 0: num_disparities is
// 32 * kFullBlocks, so away from the left border a pixel is that many whole blocks and nothing
// else (no per-pixel block count, tail or null checks); 0: any num_disparities. kUpdate:
// `vertical` is given.
template <int kPlaneStride, int kFullBlocks, bool kUpdate>
void HammingCostRowAvx2(const uint64_t* left, const uint64_t* right_reversed, int width, int num_disparities,
                        int stride, uint8_t invalid_cost, uint8_t* costs, uint16_t* vertical) {
  const int plane_stride = kPlaneStride > 0 ? kPlaneStride : width + kPlanePadding;
  thread_local std::vector<uint8_t> planes_storage;
  planes_storage.resize(static_cast<size_t>(kNibbles) * plane_stride);
  uint8_t* planes = planes_storage.data();
  NibblePlanes(right_reversed, width, plane_stride, planes);
  constexpr int kChunk = 64;  // left pixels whose broadcasts are prepared at a time
  alignas(32) uint32_t broadcasts[kChunk * kNibbles];
  for (int x0 = 0; x0 < width; x0 += kChunk) {
    const int count = std::min(kChunk, width - x0);
    NibbleBroadcasts(left + x0, count, broadcasts);
    // Pixels x >= num_disparities - 1 have a right pixel for every disparity.
    const int first_full = std::clamp(num_disparities - 1 - x0, 0, count);
    for (int i = 0; i < count; ++i) {
      const int x = x0 + i;
      uint8_t* c = costs + static_cast<size_t>(x) * stride;
      uint16_t* v = kUpdate ? vertical + static_cast<size_t>(x) * stride : nullptr;
      const uint8_t* r = planes + (width - 1 - x);  // r[d] = the entry of right pixel x - d
      const uint32_t* nibbles = broadcasts + kNibbles * i;
      if constexpr (kFullBlocks > 0) {
        if (i >= first_full) {
          HammingFullBlocks<kFullBlocks, kPlaneStride, kUpdate>(r, plane_stride, nibbles, c, v);
          continue;
        }
      }
      const int valid = std::min(x + 1, num_disparities);  // d > x: no right pixel (left border)
      int d0 = 0;
      if (valid == num_disparities) {
        // Away from the left border: the whole blocks together.
        const int blocks = num_disparities / 32;
        HammingFullBlocks<kPlaneStride, kUpdate>(blocks, r, plane_stride, nibbles, c, v);
        d0 = 32 * blocks;
      }
      // The rest: 32 lanes while they stay inside the pixel's stride (a multiple of 16), then 16.
      for (; d0 < num_disparities && d0 + 32 <= stride; d0 += 32) {
        HammingBlock<32, kPlaneStride>(r + d0, plane_stride, nibbles, valid - d0, num_disparities - d0, invalid_cost,
                                       c + d0, v == nullptr ? nullptr : v + d0);
      }
      if (d0 < num_disparities) {
        HammingBlock<16, kPlaneStride>(r + d0, plane_stride, nibbles, valid - d0, num_disparities - d0, invalid_cost,
                                       c + d0, v == nullptr ? nullptr : v + d0);
      }
    }
  }
}

// HammingCostRowAvx2 with the plane stride and, for 32, 64, 96 or 128 disparities, the block
// count as constants.
template <int kPlaneStride, bool kUpdate>
void HammingCostRowAvx2Blocks(const uint64_t* left, const uint64_t* right_reversed, int width, int num_disparities,
                              int stride, uint8_t invalid_cost, uint8_t* costs, uint16_t* vertical) {
  const auto row = [&](auto blocks) {
    HammingCostRowAvx2<kPlaneStride, decltype(blocks)::value, kUpdate>(left, right_reversed, width, num_disparities,
                                                                       stride, invalid_cost, costs, vertical);
  };
  switch (num_disparities % 32 == 0 ? num_disparities / 32 : 0) {
    case 1: return row(std::integral_constant<int, 1>{});
    case 2: return row(std::integral_constant<int, 2>{});
    case 3: return row(std::integral_constant<int, 3>{});
    case 4: return row(std::integral_constant<int, 4>{});
    default: return row(std::integral_constant<int, 0>{});
  }
}

constexpr int kFixedPlaneStride = 1024 + kPlanePadding;

void HammingCostRowAvx2(const uint64_t* left, const uint64_t* right_reversed, int width, int num_disparities,
                        int stride, uint8_t invalid_cost, uint8_t* costs, uint16_t* vertical = nullptr) {
  const bool fixed = width + kPlanePadding <= kFixedPlaneStride;
  if (vertical != nullptr) {
    return fixed ? HammingCostRowAvx2Blocks<kFixedPlaneStride, true>(left, right_reversed, width, num_disparities,
                                                                     stride, invalid_cost, costs, vertical)
                 : HammingCostRowAvx2Blocks<0, true>(left, right_reversed, width, num_disparities, stride,
                                                     invalid_cost, costs, vertical);
  }
  return fixed ? HammingCostRowAvx2Blocks<kFixedPlaneStride, false>(left, right_reversed, width, num_disparities,
                                                                    stride, invalid_cost, costs, nullptr)
               : HammingCostRowAvx2Blocks<0, false>(left, right_reversed, width, num_disparities, stride, invalid_cost,
                                                    costs, nullptr);
}
#endif

}  // namespace

void HammingCostRow(const uint64_t* left, const uint64_t* right_reversed, int width,
                    int num_disparities, int stride, uint8_t invalid_cost, uint8_t* costs, bool vectorised) {
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VBMI__)
  if (vectorised) return HammingCostRowAvx512(left, right_reversed, width, num_disparities, stride, invalid_cost, costs);
#elif defined(__AVX2__)
  if (vectorised) return HammingCostRowAvx2(left, right_reversed, width, num_disparities, stride, invalid_cost, costs);
#else
  (void)vectorised;
#endif
  HammingCostRowPortable(left, right_reversed, width, num_disparities, stride, invalid_cost, costs);
}

void HammingCostRowUpdate(const uint64_t* left, const uint64_t* right_reversed, int width, int num_disparities,
                          int stride, uint8_t invalid_cost, uint8_t* costs, uint16_t* vertical, bool vectorised) {
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VBMI__)
  if (vectorised) {
    return HammingCostRowAvx512(left, right_reversed, width, num_disparities, stride, invalid_cost, costs, vertical);
  }
#elif defined(__AVX2__)
  if (vectorised) {
    return HammingCostRowAvx2(left, right_reversed, width, num_disparities, stride, invalid_cost, costs, vertical);
  }
#else
  (void)vectorised;
#endif
  // One pass: each pixel's new costs, then vertical += new - old and the costs replaced
  // (entries num_disparities .. stride - 1 are left alone: they would add and take the same).
  alignas(64) uint8_t fresh[kMaxDisparities];
  for (int x = 0; x < width; ++x) {
    uint8_t* __restrict c = costs + static_cast<size_t>(x) * stride;
    uint16_t* __restrict v = vertical + static_cast<size_t>(x) * stride;
    const uint64_t l = left[x];
    const uint64_t* __restrict r = right_reversed + (width - 1 - x);  // r[d] = right[x - d]
    const int valid = std::min(x + 1, num_disparities);
    for (int d = 0; d < valid; ++d) fresh[d] = static_cast<uint8_t>(std::popcount(l ^ r[d]));
    for (int d = valid; d < num_disparities; ++d) fresh[d] = invalid_cost;
    for (int d = 0; d < num_disparities; ++d) {
      v[d] = static_cast<uint16_t>(v[d] + fresh[d] - c[d]);
      c[d] = fresh[d];
    }
  }
}

namespace {

inline void Sort2(float& a, float& b) {
  const float lo = std::min(a, b);
  b = std::max(a, b);
  a = lo;
}

// Median of nine (Devillard's 19 compare-exchanges), branch-free so it vectorises over x.
inline float Median9(float p0, float p1, float p2, float p3, float p4, float p5, float p6, float p7, float p8) {
  Sort2(p1, p2); Sort2(p4, p5); Sort2(p7, p8);
  Sort2(p0, p1); Sort2(p3, p4); Sort2(p6, p7);
  Sort2(p1, p2); Sort2(p4, p5); Sort2(p7, p8);
  Sort2(p0, p3); Sort2(p5, p8); Sort2(p4, p7);
  Sort2(p3, p6); Sort2(p1, p4); Sort2(p2, p5);
  Sort2(p4, p7); Sort2(p4, p2); Sort2(p6, p4);
  Sort2(p4, p2);
  return p4;
}

}  // namespace

void Median3x3Row(const float* above, const float* row, const float* below, int width, float* out) {
  const int w = width;
  const float* __restrict a = above;
  const float* __restrict b = row;
  const float* __restrict c = below;
  float* __restrict o = out;
  // Replicated columns: the first and last by hand.
  auto at = [w](const float* r, int x) { return r[std::clamp(x, 0, w - 1)]; };
  auto border = [&](int x) {
    return Median9(at(a, x - 1), at(a, x), at(a, x + 1), at(b, x - 1), at(b, x), at(b, x + 1), at(c, x - 1), at(c, x),
                   at(c, x + 1));
  };
  o[0] = border(0);
  for (int x = 1; x < w - 1; ++x) {
    o[x] = Median9(a[x - 1], a[x], a[x + 1], b[x - 1], b[x], b[x + 1], c[x - 1], c[x], c[x + 1]);
  }
  if (w > 1) o[w - 1] = border(w - 1);
}

void Median3x3Rows(const cv::Mat& in, cv::Mat& out, int y_begin, int y_end) {
  const int h = in.rows;
  for (int y = y_begin; y < y_end; ++y) {
    // Replicated borders: the rows above and below clamped.
    Median3x3Row(in.ptr<float>(std::max(y - 1, 0)), in.ptr<float>(y), in.ptr<float>(std::min(y + 1, h - 1)), in.cols,
                 out.ptr<float>(y));
  }
}

void Median3x3(const cv::Mat& in, cv::Mat& out) {
  out.create(in.size(), CV_32FC1);
  Median3x3Rows(in, out, 0, in.rows);
}

uint8_t* CostWindow::Slot(int k) const {
  const int window = 2 * radius_ + 1;
  const size_t row_size = static_cast<size_t>(rows_.width) * stride_;
  return ring_.data() + row_size * static_cast<size_t>(((k % window) + window) % window);
}

void CostWindow::Compute(int k) {
  const int y = std::clamp(k, 0, rows_.height - 1);
  HammingCostRow(rows_.Left(y), rows_.RightReversed(y), rows_.width, n_, stride_, invalid_cost_, Slot(k));
}

void CostWindow::Start(const CensusImage& left, const std::vector<uint64_t>& right_reversed,
                       int num_disparities, int radius, int y, int step) {
  CensusRowSource rows;
  rows.left = left.bits.data();
  rows.right_reversed = right_reversed.data();
  rows.width = left.width;
  rows.height = left.height;
  rows.ring_rows = std::max(left.height, 1);
  rows.bit_count = left.bit_count;
  Start(rows, num_disparities, radius, y, step);
}

void CostWindow::Start(const CensusRowSource& rows, int num_disparities, int radius, int y, int step) {
  rows_ = rows;
  n_ = num_disparities;
  stride_ = CostStride(num_disparities);
  radius_ = radius;
  y_ = y;
  step_ = step;
  invalid_cost_ = static_cast<uint8_t>(rows.bit_count);
  const size_t row_size = static_cast<size_t>(rows.width) * stride_;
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
  const size_t row_size = static_cast<size_t>(rows_.width) * stride_;
  uint16_t* __restrict v = vertical_.data();
  if (radius_ > 0) {
    // The entering row takes the leaving row's slot: one pass replaces it and updates the sum.
    const int y = std::clamp(entering, 0, rows_.height - 1);
    HammingCostRowUpdate(rows_.Left(y), rows_.RightReversed(y), rows_.width, n_, stride_, invalid_cost_,
                         Slot(leaving), v);
  } else {
    Compute(entering);
    const uint8_t* __restrict in = Slot(entering);
    for (size_t i = 0; i < row_size; ++i) v[i] = in[i];
  }
  y_ += step_;
}


void LeftWinners(const uint16_t* agg, int width, int stride, int n, bool vectorised, uint16_t* left_best) {
  int x = 0;
  // Left border: only d <= x has a right pixel.
  for (; x < std::min(n - 1, width); ++x) {
    const uint16_t* a = agg + static_cast<size_t>(x) * stride;
    int best = 0;
    for (int d = 1; d <= x; ++d) {
      if (a[d] < a[best]) best = d;
    }
    left_best[x] = static_cast<uint16_t>(best);
  }
#if defined(__AVX512F__) && defined(__AVX512BW__)
  if (vectorised && stride == 16) {
    // Up to 16 disparities: one 256-bit register per pixel.
    const __mmask16 tail_mask = n >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << n) - 1u);
    const __m256i never = _mm256_set1_epi16(-1);
    for (; x < width; ++x) {
      const uint16_t* a = agg + static_cast<size_t>(x) * stride;
      const __m256i v = _mm256_mask_loadu_epi16(never, tail_mask, a);
      const __m128i q = _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1)));
      const __mmask16 hit = _mm256_cmpeq_epi16_mask(v, _mm256_set1_epi16(static_cast<int16_t>(_mm_cvtsi128_si32(q))));
      left_best[x] = static_cast<uint16_t>(__builtin_ctz(hit));
    }
  }
  if (vectorised && stride % 32 == 0) {
    const int blocks = stride / 32;
    const int tail = n - 32 * (blocks - 1);  // real lanes in the last block, 1..32
    const __mmask32 tail_mask = tail >= 32 ? 0xFFFFFFFFu : ((1u << tail) - 1u);
    const __m512i never = _mm512_set1_epi16(-1);
    for (; x < width; ++x) {
      const uint16_t* a = agg + static_cast<size_t>(x) * stride;
      __m512i m = blocks == 1 ? _mm512_mask_loadu_epi16(never, tail_mask, a) : _mm512_loadu_si512(a);
      for (int b = 1; b < blocks; ++b) {
        const __m512i v = b == blocks - 1 ? _mm512_mask_loadu_epi16(never, tail_mask, a + 32 * b)
                                          : _mm512_loadu_si512(a + 32 * b);
        m = _mm512_min_epu16(m, v);
      }
      const __m256i h = _mm256_min_epu16(_mm512_castsi512_si256(m), _mm512_castsi512_si256(_mm512_shuffle_i64x2(m, m, 0xEE)));
      const __m128i q = _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1)));
      const __m512i target = _mm512_set1_epi16(static_cast<int16_t>(_mm_cvtsi128_si32(q)));
      int best = 0;
      for (int b = 0; b < blocks; ++b) {
        const __mmask32 hit = _mm512_cmpeq_epi16_mask(_mm512_loadu_si512(a + 32 * b), target) &
                              (b == blocks - 1 ? tail_mask : 0xFFFFFFFFu);
        if (hit != 0) {
          best = 32 * b + __builtin_ctz(hit);
          break;
        }
      }
      left_best[x] = static_cast<uint16_t>(best);
    }
  }
#elif defined(__AVX2__)
  if (vectorised && stride % 16 == 0) {
    // AVX2 (no AVX-512): the minimum of 16 costs per register by vphminposuw, then the first
    // lane holding it (the smaller d on ties, as the packed minimum below).
    const int blocks = stride / 16;
    const int tail = n - 16 * (blocks - 1);  // real lanes in the last block, 1..16
    const __m256i tail_mask = _mm256_cmpgt_epi16(_mm256_set1_epi16(static_cast<int16_t>(tail)),
                                                 _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
    const uint32_t tail_bits = static_cast<uint32_t>(_mm256_movemask_epi8(tail_mask));
    const __m256i never = _mm256_set1_epi16(-1);
    auto load = [&](const uint16_t* a, int b) {
      const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a + 16 * b));
      return b == blocks - 1 ? _mm256_blendv_epi8(never, v, tail_mask) : v;
    };
    for (; x < width; ++x) {
      const uint16_t* a = agg + static_cast<size_t>(x) * stride;
      __m256i m = load(a, 0);
      for (int b = 1; b < blocks; ++b) m = _mm256_min_epu16(m, load(a, b));
      const __m128i q = _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1)));
      const __m256i target = _mm256_set1_epi16(static_cast<int16_t>(_mm_cvtsi128_si32(q)));
      int best = 0;
      for (int b = 0; b < blocks; ++b) {
        const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a + 16 * b));
        const uint32_t hit = static_cast<uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi16(v, target))) &
                             (b == blocks - 1 ? tail_bits : 0xFFFFFFFFu);
        if (hit != 0) {
          best = 16 * b + __builtin_ctz(hit) / 2;
          break;
        }
      }
      left_best[x] = static_cast<uint16_t>(best);
    }
  }
#else
  (void)vectorised;
#endif
  for (; x < width; ++x) {
    const uint16_t* __restrict a = agg + static_cast<size_t>(x) * stride;
    uint32_t best = std::numeric_limits<uint32_t>::max();
    for (int d = 0; d < n; ++d) best = std::min(best, (static_cast<uint32_t>(a[d]) << kDisparityBits) | d);
    left_best[x] = static_cast<uint16_t>(best & (kMaxDisparities - 1));
  }
}

void RightWinners(const uint16_t* agg, int width, int stride, int n, bool vectorised, uint32_t* right_best) {
  // Right pixel x - d sees left pixel x at disparity d. Consecutive left pixels update windows
  // of right_best shifted by one entry, which would stall every load on the previous store;
  // visiting x in steps of 16 shifts the windows by whole 16-entry blocks instead, so each
  // load meets a store of exactly its own block.
  const int first = std::max(n - 1, 0);  // from here on, every d has a right pixel
#if defined(__AVX512F__) && defined(__AVX512BW__)
  if (vectorised && stride % 16 == 0) {
    const int quads = (n + 15) / 16;
    const int tail = n - 16 * (quads - 1);
    const __mmask16 tail_mask = tail >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << tail) - 1u);
    const __m512i lanes = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
    for (int phase = 0; phase < 16; ++phase) {
      for (int x = first + ((phase - first) % 16 + 16) % 16; x < width; x += 16) {
        const uint16_t* a = agg + static_cast<size_t>(x) * stride;
        uint32_t* rb = right_best + (width - 1 - x);  // rb[d] = right pixel x - d
        for (int q = 0; q < quads; ++q) {
          const __mmask16 mask = q == quads - 1 ? tail_mask : static_cast<__mmask16>(0xFFFF);
          const __m512i cost = _mm512_cvtepu16_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(a + 16 * q)));
          const __m512i packed = _mm512_or_si512(_mm512_slli_epi32(cost, kDisparityBits),
                                                 _mm512_add_epi32(lanes, _mm512_set1_epi32(16 * q)));
          const __m512i old = _mm512_loadu_si512(rb + 16 * q);
          _mm512_mask_storeu_epi32(rb + 16 * q, mask, _mm512_min_epu32(old, packed));
        }
      }
    }
  } else
#else
  (void)vectorised;
#endif
  {
    for (int phase = 0; phase < 16; ++phase) {
      for (int x = first + ((phase - first) % 16 + 16) % 16; x < width; x += 16) {
        const uint16_t* __restrict a = agg + static_cast<size_t>(x) * stride;
        uint32_t* __restrict rb = right_best + (width - 1 - x);
        for (int d = 0; d < n; ++d) {
          rb[d] = std::min(rb[d], (static_cast<uint32_t>(a[d]) << kDisparityBits) | static_cast<uint32_t>(d));
        }
      }
    }
  }
  // Left border (x < n - 1): only d <= x has a right pixel.
  for (int x = 0; x < std::min(first, width); ++x) {
    const uint16_t* a = agg + static_cast<size_t>(x) * stride;
    for (int d = 0; d <= x; ++d) {
      uint32_t& r = right_best[width - 1 - x + d];
      r = std::min(r, (static_cast<uint32_t>(a[d]) << kDisparityBits) | static_cast<uint32_t>(d));
    }
  }
}

namespace {

void HorizontalBox(const uint16_t* vertical, int w, int stride, int r, uint16_t* box) {
  const size_t row_size = static_cast<size_t>(w) * stride;
  if (r == 0) {
    std::copy(vertical, vertical + row_size, box);
    return;
  }
  uint16_t* __restrict acc = box;
  std::fill(acc, acc + stride, uint16_t{0});
  for (int k = -r; k <= r; ++k) {
    const uint16_t* v = vertical + static_cast<size_t>(std::clamp(k, 0, w - 1)) * stride;
    for (int d = 0; d < stride; ++d) acc[d] = static_cast<uint16_t>(acc[d] + v[d]);
  }
  for (int x = 1; x < w; ++x) {
    const uint16_t* __restrict before = box + static_cast<size_t>(x - 1) * stride;
    uint16_t* __restrict out = box + static_cast<size_t>(x) * stride;
    const uint16_t* __restrict add = vertical + static_cast<size_t>(std::min(x + r, w - 1)) * stride;
    const uint16_t* __restrict sub = vertical + static_cast<size_t>(std::max(x - r - 1, 0)) * stride;
    for (int d = 0; d < stride; ++d) out[d] = static_cast<uint16_t>(before[d] + add[d] - sub[d]);
  }
}

#if defined(__AVX512F__) && defined(__AVX512BW__)
// The fused pass for a stride of 32 * kBlocks. Per left pixel x: the box is the previous one
// plus the column entering minus the one leaving (kBlocks registers of 32 costs); the
// candidates (cost << kDisparityBits | d) in 2 * kBlocks registers of 16 give the left winner
// by a horizontal min; lane d of the window `right` holds the best so far of right pixel
// x - d, so the candidates update it lane by lane, its lane n - 1 (right pixel x - n + 1,
// which no later left pixel sees) is final, and a shift by one lane moves it on to x + 1.
template <int kBlocks>
void BoxAndWinnersAvx512(const uint16_t* vertical, int width, int n, int r, bool left_right, uint16_t* box,
                         uint16_t* left_best, uint32_t* right_best) {
  constexpr int kStride = 32 * kBlocks;
  constexpr int kQuads = 2 * kBlocks;
  const __m512i never = _mm512_set1_epi32(-1);
  // The disparity of each lane, read from memory (registers are kept for the box and window).
  alignas(64) static constexpr auto kIndex = [] {
    std::array<uint32_t, 256> a{};
    for (int d = 0; d < 256; ++d) a[d] = static_cast<uint32_t>(d);
    return a;
  }();
  auto index = [](int q) { return _mm512_load_si512(kIndex.data() + 16 * q); };
  // Lanes of disparities < n (the rest of the stride is padding).
  __mmask16 full[kQuads];
  for (int q = 0; q < kQuads; ++q) full[q] = _mm512_cmplt_epi32_mask(index(q), _mm512_set1_epi32(n));
  const int emit_quad = (n - 1) / 16;
  const __m512i emit_lane = _mm512_set1_epi32((n - 1) % 16);
  auto column = [&](int x) { return vertical + static_cast<size_t>(std::clamp(x, 0, width - 1)) * kStride; };

  __m512i sum[kBlocks];
  for (int b = 0; b < kBlocks; ++b) sum[b] = _mm512_setzero_si512();
  for (int k = -r; k <= r; ++k) {
    for (int b = 0; b < kBlocks; ++b) sum[b] = _mm512_add_epi16(sum[b], _mm512_loadu_si512(column(k) + 32 * b));
  }
  __m512i window[kQuads];
  for (int q = 0; q < kQuads; ++q) window[q] = never;
  for (int x = 0; x < width; ++x) {
    if (x > 0) {
      const uint16_t* add = column(x + r);
      const uint16_t* sub = column(x - r - 1);
      for (int b = 0; b < kBlocks; ++b) {
        sum[b] = _mm512_sub_epi16(_mm512_add_epi16(sum[b], _mm512_loadu_si512(add + 32 * b)),
                                  _mm512_loadu_si512(sub + 32 * b));
      }
    }
    uint16_t* out = box + static_cast<size_t>(x) * kStride;
    for (int b = 0; b < kBlocks; ++b) _mm512_storeu_si512(out + 32 * b, sum[b]);
    const bool border = x + 1 < n;  // left border: only d <= x has a right pixel
    const __m512i limit = _mm512_set1_epi32(x + 1);
    __m512i best = never;
    for (int q = 0; q < kQuads; ++q) {
      const __m512i costs = _mm512_cvtepu16_epi32(q % 2 == 0 ? _mm512_castsi512_si256(sum[q / 2])
                                                             : _mm512_extracti64x4_epi64(sum[q / 2], 1));
      const __mmask16 valid = border ? _mm512_cmplt_epi32_mask(index(q), limit) : full[q];
      const __m512i candidate = _mm512_mask_or_epi32(never, valid, _mm512_slli_epi32(costs, kDisparityBits), index(q));
      best = _mm512_min_epu32(best, candidate);
      if (left_right) window[q] = _mm512_min_epu32(window[q], candidate);
    }
    left_best[x] = static_cast<uint16_t>(_mm512_reduce_min_epu32(best) & (kMaxDisparities - 1));
    if (!left_right) continue;
    if (x >= n - 1) {
      __m512i last = window[0];
      for (int q = 1; q < kQuads; ++q) last = q == emit_quad ? window[q] : last;
      right_best[width - 1 - (x - n + 1)] =
          static_cast<uint32_t>(_mm_cvtsi128_si32(_mm512_castsi512_si128(_mm512_permutexvar_epi32(emit_lane, last))));
    }
    for (int q = kQuads - 1; q > 0; --q) window[q] = _mm512_alignr_epi32(window[q], window[q - 1], 15);
    window[0] = _mm512_alignr_epi32(window[0], never, 15);
  }
  if (!left_right) return;
  // The right pixels the last left pixels still saw: width - 1 - j in lane j (after the last
  // shift, lane j + 1).
  alignas(64) uint32_t lanes[kStride];
  for (int q = 0; q < kQuads; ++q) _mm512_store_si512(lanes + 16 * q, window[q]);
  for (int j = 0; j < n - 1; ++j) {
    const int xr = width - 1 - j;
    if (xr >= 0 && xr > width - n) right_best[width - 1 - xr] = lanes[j + 1];
  }
}
#endif


#if defined(__AVX2__) && !(defined(__AVX512F__) && defined(__AVX512BW__))
// The fused pass on AVX2 for a stride of 16 * kBlocks: the box in kBlocks registers of 16
// costs (the previous box plus the column entering minus the one leaving); candidates are the
// box's costs with "never" (0xFFFF) in lanes without a right pixel (d > x) or beyond n. The
// left winner is their minimum (vphminposuw) and the first lane holding it. Without 32-bit
// packed (cost << kDisparityBits | d) lanes (AVX2 has half the registers), the right winners'
// window keeps costs and disparities in separate registers: lane d of block q holds the best
// so far of right pixel x - d; a strictly smaller candidate replaces it (the window sees its
// right pixel's disparities in increasing order, so ties keep the smaller d, as the packed
// minimum does); lane n - 1 is final and a shift by one lane moves the window on to x + 1.
// right_best gets the winners' disparities only (the cost bits 0).
// Costs must be below 0xFFFF (box sums of census costs are at most 15 * 15 * 64).
template <int kBlocks, bool kLeftRight>
void BoxAndWinnersAvx2(const uint16_t* vertical, int width, int n, int r, uint16_t* box, uint16_t* left_best,
                       uint32_t* right_best) {
  constexpr int kStride = 16 * kBlocks;
  const __m256i never = _mm256_set1_epi16(-1);
  alignas(32) static constexpr auto kIndex = [] {
    std::array<uint16_t, 16 * 20> a{};
    for (size_t d = 0; d < a.size(); ++d) a[d] = static_cast<uint16_t>(d);
    return a;
  }();
  auto index = [](int q) { return _mm256_load_si256(reinterpret_cast<const __m256i*>(kIndex.data() + 16 * q)); };
  auto load = [](const uint16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); };
  // Lanes at or beyond n (all in the last block) are never candidates: all ones there, or-ed
  // into the costs.
  const __m256i padding = _mm256_cmpgt_epi16(index(kBlocks - 1), _mm256_set1_epi16(static_cast<int16_t>(n - 1)));
  // Lane n - 1 is in the last block (the caller checks n > 16 * (kBlocks - 1)).
  const __m256i emit_pair = _mm256_set1_epi32((n - 1) % 16 / 2);  // the 32-bit lane holding lane n - 1
  const int emit_shift = 16 * ((n - 1) % 2);
  auto column = [&](int x) { return vertical + static_cast<size_t>(std::clamp(x, 0, width - 1)) * kStride; };
  // One lane up across the blocks: lane j of block q from lane j - 1, lane 0 from lane 15 of
  // block q - 1 (alignr within 128-bit lanes, over the pair of halves from permute2x128).
  auto shift = [](__m256i block, __m256i below) {
    return _mm256_alignr_epi8(block, _mm256_permute2x128_si256(block, below, 0x03), 14);
  };
  auto lane = [&](__m256i v) {
    const uint32_t pair = static_cast<uint32_t>(_mm256_cvtsi256_si32(_mm256_permutevar8x32_epi32(v, emit_pair)));
    return (pair >> emit_shift) & 0xFFFFu;
  };

  // The box of x = -1 (columns -r - 1 .. r - 1, clamped), so every pixel's box is the previous
  // one plus the column entering minus the one leaving (uint16 arithmetic wraps exactly).
  __m256i sum[kBlocks];
  for (int q = 0; q < kBlocks; ++q) sum[q] = _mm256_setzero_si256();
  for (int k = -r - 1; k < r; ++k) {
    for (int q = 0; q < kBlocks; ++q) sum[q] = _mm256_add_epi16(sum[q], load(column(k) + 16 * q));
  }
  __m256i window_cost[kBlocks];
  __m256i window_d[kBlocks];
  for (int q = 0; q < kBlocks; ++q) {
    window_cost[q] = never;
    window_d[q] = _mm256_setzero_si256();
  }
  // One left pixel; kBorder: x < n - 1, where only d <= x has a right pixel and no right pixel
  // is final yet; kClamp: the box's entering or leaving column may lie outside the row
  // (x + r > width - 1 or x - r - 1 < 0). The phases are separate loops, without per-pixel
  // branches (the clamps were a tenth of the interior's instructions).
  auto pixel = [&](int x, auto border, auto clamp) {
    constexpr bool kBorder = decltype(border)::value;
    constexpr bool kClamp = decltype(clamp)::value;
    const uint16_t* add = vertical + static_cast<size_t>(kClamp ? std::min(x + r, width - 1) : x + r) * kStride;
    const uint16_t* sub = vertical + static_cast<size_t>(kClamp ? std::max(x - r - 1, 0) : x - r - 1) * kStride;
    for (int q = 0; q < kBlocks; ++q) {
      sum[q] = _mm256_sub_epi16(_mm256_add_epi16(sum[q], load(add + 16 * q)), load(sub + 16 * q));
    }
    uint16_t* out = box + static_cast<size_t>(x) * kStride;
    for (int q = 0; q < kBlocks; ++q) _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + 16 * q), sum[q]);
    __m256i candidate[kBlocks];
    if constexpr (kBorder) {
      const __m256i limit = _mm256_set1_epi16(static_cast<int16_t>(x));
      for (int q = 0; q < kBlocks; ++q) candidate[q] = _mm256_or_si256(sum[q], _mm256_cmpgt_epi16(index(q), limit));
    } else {
      for (int q = 0; q < kBlocks; ++q) candidate[q] = sum[q];
    }
    candidate[kBlocks - 1] = _mm256_or_si256(candidate[kBlocks - 1], padding);
    __m256i m = candidate[0];
    for (int q = 1; q < kBlocks; ++q) m = _mm256_min_epu16(m, candidate[q]);
    const __m128i h = _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1)));
    const __m256i target = _mm256_broadcastw_epi16(h);
    // The first lane holding it, without a branch per block (which block wins is random, and
    // the mispredictions cost more than the search): one bit per lane, the equality masks of
    // two blocks narrowed to bytes (vpacksswb packs within 128-bit halves, vpermq puts the
    // quarters back in lane order), four blocks per 64-bit word, the last word first so the
    // first hit is kept. The last word is taken untested: when it has no hit, a word before it
    // holds the minimum and replaces it (so with up to four blocks there is no test at all).
    const __m256i zero = _mm256_setzero_si256();
    auto pair_hits = [&](int q) {  // bit j: lane j of blocks q, q + 1 (zero past the last block)
      const __m256i a = _mm256_cmpeq_epi16(candidate[q], target);
      const __m256i b = q + 1 < kBlocks ? _mm256_cmpeq_epi16(candidate[q + 1], target) : zero;
      const __m256i bytes = _mm256_permute4x64_epi64(_mm256_packs_epi16(a, b), 0xD8);
      return static_cast<uint64_t>(static_cast<uint32_t>(_mm256_movemask_epi8(bytes)));
    };
    int best = 0;
    for (int q = (kBlocks - 1) / 4 * 4; q >= 0; q -= 4) {
      const uint64_t hits = q + 2 < kBlocks ? pair_hits(q) | pair_hits(q + 2) << 32 : pair_hits(q);
      best = q + 4 >= kBlocks || hits != 0 ? 16 * q + std::countr_zero(hits) : best;
    }
    left_best[x] = static_cast<uint16_t>(best);
    if constexpr (kLeftRight) {
      for (int q = 0; q < kBlocks; ++q) {
        const __m256i kept = _mm256_min_epu16(window_cost[q], candidate[q]);
        const __m256i unchanged = _mm256_cmpeq_epi16(kept, window_cost[q]);
        window_d[q] = _mm256_blendv_epi8(index(q), window_d[q], unchanged);
        window_cost[q] = kept;
      }
      if constexpr (!kBorder) {
        // Only the disparity, which the left-right check reads (extracting the cost too was a
        // twentieth of the pass's instructions).
        right_best[width - 1 - (x - n + 1)] = lane(window_d[kBlocks - 1]);
      }
      for (int q = kBlocks - 1; q > 0; --q) {
        window_cost[q] = shift(window_cost[q], window_cost[q - 1]);
        window_d[q] = shift(window_d[q], window_d[q - 1]);
      }
      window_cost[0] = shift(window_cost[0], never);
      window_d[0] = shift(window_d[0], _mm256_setzero_si256());
    }
  };
  const int border_end = std::min(n - 1, width);
  const std::true_type yes;
  const std::false_type no;
  int x = 0;
  for (; x < border_end; ++x) pixel(x, yes, yes);
  for (; x < std::min(r + 1, width); ++x) pixel(x, no, yes);  // the leaving column before the row
  for (; x < width - r; ++x) pixel(x, no, no);                 // both columns inside the row
  for (; x < width; ++x) pixel(x, no, yes);                    // the entering column past the row
  if constexpr (kLeftRight) {
    // The right pixels the last left pixels still saw: width - 1 - j in lane j (after the last
    // shift, lane j + 1).
    alignas(32) uint16_t ds[kStride];
    for (int q = 0; q < kBlocks; ++q) _mm256_store_si256(reinterpret_cast<__m256i*>(ds + 16 * q), window_d[q]);
    for (int j = 0; j < n - 1; ++j) {
      const int xr = width - 1 - j;
      if (xr >= 0 && xr > width - n) right_best[width - 1 - xr] = ds[j + 1];
    }
  }
}
#endif

#if defined(__AVX2__) && !(defined(__AVX512F__) && defined(__AVX512BW__))
constexpr int kMaxAvx2BoxBlocks = 8;  // fused AVX2 pass for strides up to 8 x 16 (128 disparities)

// BoxAndWinnersAvx2<kBlocks> for the stride's block count, chosen at compile time.
template <int kBlocks = 1>
void BoxAndWinnersAvx2Blocks(int blocks, const uint16_t* vertical, int width, int n, int r, bool left_right,
                             uint16_t* box, uint16_t* left_best, uint32_t* right_best) {
  if (blocks == kBlocks) {
    if (left_right) return BoxAndWinnersAvx2<kBlocks, true>(vertical, width, n, r, box, left_best, right_best);
    return BoxAndWinnersAvx2<kBlocks, false>(vertical, width, n, r, box, left_best, right_best);
  }
  if constexpr (kBlocks < kMaxAvx2BoxBlocks) {
    BoxAndWinnersAvx2Blocks<kBlocks + 1>(blocks, vertical, width, n, r, left_right, box, left_best, right_best);
  }
}
#endif

}  // namespace

void BoxAndWinners(const uint16_t* vertical, int width, int stride, int n, int radius, bool left_right,
                   bool vectorised, uint16_t* box, uint16_t* left_best, uint32_t* right_best) {
#if defined(__AVX512F__) && defined(__AVX512BW__)
  if (vectorised && stride % 32 == 0 && stride <= 256) {
    switch (stride / 32) {
      case 1: return BoxAndWinnersAvx512<1>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 2: return BoxAndWinnersAvx512<2>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 3: return BoxAndWinnersAvx512<3>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 4: return BoxAndWinnersAvx512<4>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 5: return BoxAndWinnersAvx512<5>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 6: return BoxAndWinnersAvx512<6>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 7: return BoxAndWinnersAvx512<7>(vertical, width, n, radius, left_right, box, left_best, right_best);
      case 8: return BoxAndWinnersAvx512<8>(vertical, width, n, radius, left_right, box, left_best, right_best);
      default: break;
    }
  }
#elif defined(__AVX2__)
  // (Lane n - 1 in the last block: the stride is n rounded up to 16, as CostStride gives.)
  if (vectorised && stride % 16 == 0 && stride <= 16 * kMaxAvx2BoxBlocks && n > stride - 16) {
    return BoxAndWinnersAvx2Blocks(stride / 16, vertical, width, n, radius, left_right, box, left_best, right_best);
  }
#endif
  HorizontalBox(vertical, width, stride, radius, box);
  LeftWinners(box, width, stride, n, vectorised, left_best);
  if (left_right) {
    std::fill(right_best, right_best + width + stride, std::numeric_limits<uint32_t>::max());
    RightWinners(box, width, stride, n, vectorised, right_best);
  }
}

namespace {

// Subpixel offsets, uniqueness and the left-right check of a row whose winners are known.
void FinishDisparityRow(const uint16_t* agg, int width, int stride, const WinnerOptions& options,
                        WinnerScratch& scratch, float* disparity_row, const uint16_t* local_vertical,
                        int local_radius) {
  const int n = options.num_disparities;
  constexpr uint32_t kNever = std::numeric_limits<uint32_t>::max();
  const float kInvalid = std::numeric_limits<float>::infinity();
  const bool lr = options.left_right_check;
  const uint16_t* left_best = scratch.left_best.data();

  if (options.subpixel == SubpixelFit::kNone) {
    for (int x = 0; x < width; ++x) disparity_row[x] = static_cast<float>(left_best[x]);
  } else {
    // The three costs around each winner first (indexed loads), then the fit over the whole
    // row at once (branch-free, so it vectorises: the divisions were the row's slowest part).
    for (auto& f : scratch.fit) f.resize(static_cast<size_t>(width));
    scratch.fit_ok.resize(static_cast<size_t>(width));
    float* __restrict c_minus = scratch.fit[0].data();
    float* __restrict c_zero = scratch.fit[1].data();
    float* __restrict c_plus = scratch.fit[2].data();
    uint8_t* __restrict ok = scratch.fit_ok.data();
    int x_gathered = 0;
#if defined(__AVX2__)
    {
      // The loop below eight pixels at a time: the costs at d0 - 1, d0 and d0 + 1 by two masked
      // gathers of 16-bit pairs per column (lanes that do not fit read nothing and hold 0),
      // summed over the local box's columns as integers (the float sums below are of integers
      // under 2^24, so exact: the same values).
      const uint16_t* source = local_vertical == nullptr ? agg : local_vertical;
      const int radius = local_vertical == nullptr ? 0 : local_radius;
      const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
      const __m256i low = _mm256_set1_epi32(0xFFFF);
      const __m256i ones = _mm256_set1_epi32(1);
      const __m256i strides = _mm256_set1_epi32(stride);
      const __m256i last_column = _mm256_set1_epi32(width - 1);
      const int* base = reinterpret_cast<const int*>(source);
      for (; x_gathered + 8 <= width; x_gathered += 8) {
        const int x = x_gathered;
        const __m256i xs = _mm256_add_epi32(_mm256_set1_epi32(x), lanes);
        const __m256i d0 = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(left_best + x)));
        const __m256i valid = _mm256_min_epi32(_mm256_add_epi32(xs, ones), _mm256_set1_epi32(n));
        const __m256i fit = _mm256_and_si256(_mm256_cmpgt_epi32(d0, _mm256_setzero_si256()),
                                             _mm256_cmpgt_epi32(valid, _mm256_add_epi32(d0, ones)));
        const __m256i below_d0 = _mm256_sub_epi32(d0, ones);
        __m256i sum_minus = _mm256_setzero_si256();
        __m256i sum_zero = _mm256_setzero_si256();
        __m256i sum_plus = _mm256_setzero_si256();
        for (int i = -radius; i <= radius; ++i) {
          const __m256i shifted = _mm256_add_epi32(xs, _mm256_set1_epi32(i));
          const __m256i column = _mm256_max_epi32(_mm256_min_epi32(shifted, last_column), _mm256_setzero_si256());
          const __m256i first = _mm256_add_epi32(_mm256_mullo_epi32(column, strides), below_d0);
          const __m256i pair = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), base, first, fit, 2);
          const __m256i next =
              _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), base, _mm256_add_epi32(first, ones), fit, 2);
          sum_minus = _mm256_add_epi32(sum_minus, _mm256_and_si256(pair, low));
          sum_zero = _mm256_add_epi32(sum_zero, _mm256_srli_epi32(pair, 16));
          sum_plus = _mm256_add_epi32(sum_plus, _mm256_srli_epi32(next, 16));
        }
        _mm256_storeu_ps(c_minus + x, _mm256_cvtepi32_ps(sum_minus));
        _mm256_storeu_ps(c_zero + x, _mm256_cvtepi32_ps(sum_zero));
        _mm256_storeu_ps(c_plus + x, _mm256_cvtepi32_ps(sum_plus));
        const __m128i fit16 = _mm_packs_epi32(_mm256_castsi256_si128(fit), _mm256_extracti128_si256(fit, 1));
        const __m128i fit8 = _mm_and_si128(_mm_packs_epi16(fit16, fit16), _mm_set1_epi8(1));
        _mm_storel_epi64(reinterpret_cast<__m128i*>(ok + x), fit8);
      }
    }
#endif
    for (int x = x_gathered; x < width; ++x) {
      const int d0 = left_best[x];
      const bool fit = d0 > 0 && d0 + 1 < std::min(x + 1, n);
      ok[x] = fit ? 1 : 0;
      if (!fit) {
        c_minus[x] = c_zero[x] = c_plus[x] = 0.0f;
      } else if (local_vertical == nullptr) {
        const uint16_t* a = agg + static_cast<size_t>(x) * stride;
        c_minus[x] = a[d0 - 1];
        c_zero[x] = a[d0];
        c_plus[x] = a[d0 + 1];
      } else {
        float c[3] = {0.0f, 0.0f, 0.0f};
        for (int i = -local_radius; i <= local_radius; ++i) {
          const uint16_t* v = local_vertical + static_cast<size_t>(std::clamp(x + i, 0, width - 1)) * stride;
          c[0] += v[d0 - 1];
          c[1] += v[d0];
          c[2] += v[d0 + 1];
        }
        c_minus[x] = c[0];
        c_zero[x] = c[1];
        c_plus[x] = c[2];
      }
    }
    const bool parabola = options.subpixel == SubpixelFit::kParabola;
    int x = 0;
#if defined(__AVX2__)
    // The loop below eight pixels at a time (the compiler left it scalar): the same operations
    // in the same order (no contraction), max / min for std::max / std::clamp (the costs are
    // finite and not negative, so they pick the same values).
    const __m256 half = _mm256_set1_ps(0.5f);
    const __m256 two = _mm256_set1_ps(2.0f);
    const __m256 one = _mm256_set1_ps(1.0f);
    const __m256 zero = _mm256_setzero_ps();
    for (; x + 8 <= width; x += 8) {
      const __m256 cm = _mm256_loadu_ps(c_minus + x);
      const __m256 c0 = _mm256_loadu_ps(c_zero + x);
      const __m256 cp = _mm256_loadu_ps(c_plus + x);
      const __m256 denominator = parabola ? _mm256_add_ps(_mm256_sub_ps(cm, _mm256_mul_ps(two, c0)), cp)
                                          : _mm256_sub_ps(_mm256_max_ps(cm, cp), c0);
      const __m256i fit = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(ok + x)));
      const __m256 usable = _mm256_and_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(fit, _mm256_setzero_si256())),
                                          _mm256_cmp_ps(denominator, zero, _CMP_GT_OQ));
      const __m256 ratio =
          _mm256_div_ps(_mm256_mul_ps(half, _mm256_sub_ps(cm, cp)), _mm256_blendv_ps(one, denominator, usable));
      const __m256 offset = _mm256_max_ps(_mm256_min_ps(ratio, half), _mm256_set1_ps(-0.5f));
      const __m256 d = _mm256_cvtepi32_ps(
          _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(left_best + x))));
      _mm256_storeu_ps(disparity_row + x, _mm256_add_ps(d, _mm256_and_ps(offset, usable)));
    }
#endif
    for (; x < width; ++x) {
      // Parabola: offset 0.5 (c- - c+) / (c- - 2 c0 + c+); equiangular (symmetric V, suits
      // L1-like costs such as Hamming): 0.5 (c- - c+) / (max(c-, c+) - c0). Either clamped to
      // (-0.5, 0.5), and 0 where the denominator is not positive.
      const float denominator = parabola ? c_minus[x] - 2.0f * c_zero[x] + c_plus[x]
                                         : std::max(c_minus[x], c_plus[x]) - c_zero[x];
      const bool usable = ok[x] != 0 && denominator > 0.0f;
      const float offset = std::clamp(0.5f * (c_minus[x] - c_plus[x]) / (usable ? denominator : 1.0f), -0.5f, 0.5f);
      disparity_row[x] = static_cast<float>(left_best[x]) + (usable ? offset : 0.0f);
    }
  }

  if (options.uniqueness_ratio > 0.0) {
    for (int x = 0; x < width; ++x) {
      const uint16_t* __restrict a = agg + static_cast<size_t>(x) * stride;
      const int d0 = left_best[x];
      const int valid = std::min(x + 1, n);
      uint32_t second = kNever;
      for (int d = 0; d < valid; ++d) {
        if (d < d0 - 1 || d > d0 + 1) second = std::min<uint32_t>(second, a[d]);
      }
      if (second != kNever && a[d0] > (1.0 - options.uniqueness_ratio) * static_cast<double>(second)) {
        disparity_row[x] = kInvalid;
      }
    }
  }

  if (lr) {
    const uint32_t* right_best = scratch.right_best.data();
    for (int x = 0; x < width; ++x) {
      const int d0 = left_best[x];
      const int dr = static_cast<int>(right_best[width - 1 - (x - d0)] & (kMaxDisparities - 1));
      if (std::abs(dr - d0) > options.left_right_tolerance) disparity_row[x] = kInvalid;
    }
  }
}

}  // namespace

void SelectDisparityRow(const uint16_t* agg, int width, int stride, const WinnerOptions& options,
                        WinnerScratch& scratch, float* disparity_row, const uint16_t* local_vertical,
                        int local_radius) {
  const int n = options.num_disparities;
  scratch.left_best.resize(static_cast<size_t>(width));
  LeftWinners(agg, width, stride, n, true, scratch.left_best.data());
  if (options.left_right_check) {
    // One entry per right pixel in reversed order (index width - 1 - x_right), plus `stride`
    // spare entries that absorb the impossible d > x of the left border.
    scratch.right_best.assign(static_cast<size_t>(width + stride), std::numeric_limits<uint32_t>::max());
    RightWinners(agg, width, stride, n, true, scratch.right_best.data());
  }
  FinishDisparityRow(agg, width, stride, options, scratch, disparity_row, local_vertical, local_radius);
}

void BoxSelectDisparityRow(const uint16_t* vertical, int width, int stride, int radius, const WinnerOptions& options,
                           WinnerScratch& scratch, uint16_t* box, float* disparity_row) {
  scratch.left_best.resize(static_cast<size_t>(width));
  scratch.right_best.resize(static_cast<size_t>(width + stride));
  BoxAndWinners(vertical, width, stride, options.num_disparities, radius, options.left_right_check, true, box,
                scratch.left_best.data(), scratch.right_best.data());
  FinishDisparityRow(box, width, stride, options, scratch, disparity_row, nullptr, 0);
}

}  // namespace anthesis::vision::internal
