// Eight mask bytes at a time: the scans that skip the empty runs of a mask (most of an image)
// test a whole 64-bit word of bytes for "some byte set" before looking at single pixels.
#pragma once

#include <cstdint>
#include <cstring>

namespace anthesis::vision::internal {

// The high bit of each byte of v set where that byte is non-zero, the other bits clear.
inline uint64_t NonZeroBytes(uint64_t v) {
  constexpr uint64_t kLow7 = 0x7F7F7F7F7F7F7F7FULL;
  return (((v & kLow7) + kLow7) | v) & ~kLow7;
}

// NonZeroBytes of the eight bytes at p (any alignment).
inline uint64_t NonZeroBytesAt(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, sizeof v);
  return NonZeroBytes(v);
}

}  // namespace anthesis::vision::internal
