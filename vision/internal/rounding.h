// Rounding in the per-pixel loops without a libm call (std::lround is not inlined).
#pragma once

namespace anthesis::vision::internal {

// std::lround(v) for 0 <= v < 2^31: v - trunc(v) is exact, so halves round up as lround's do.
inline int RoundNonNegative(double v) {
  const int i = static_cast<int>(v);
  return v - i >= 0.5 ? i + 1 : i;
}

}  // namespace anthesis::vision::internal
