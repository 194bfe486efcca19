// Small math for the simulator's hot loops: a float 3-vector, counter-based hashing (so random
// values depend only on their inputs, never on thread scheduling), value noise, and the
// deterministic random generator the scene generator uses (the same numbers on every platform,
// unlike std:: distributions).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace anthesis::robot::sim::internal {

struct Vec3 {
  float x = 0.f, y = 0.f, z = 0.f;
  Vec3() = default;
  constexpr Vec3(float x_, float y_, float z_) : x(x_), y(y_), z(z_) {}
  explicit Vec3(const Eigen::Vector3d& v)
      : x(static_cast<float>(v.x())), y(static_cast<float>(v.y())), z(static_cast<float>(v.z())) {}
  Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  Vec3 operator*(float s) const { return {x * s, y * s, z * s}; }
  Vec3 operator-() const { return {-x, -y, -z}; }
  Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
};

inline float Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline Vec3 Normalized(const Vec3& v) {
  const float n2 = Dot(v, v);
  return n2 > 0.f ? v * (1.f / std::sqrt(n2)) : Vec3(0.f, 0.f, 1.f);
}
inline Vec3 Mul(const Vec3& a, const Vec3& b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline Vec3 Lerp(const Vec3& a, const Vec3& b, float t) { return a + (b - a) * t; }
inline float Clamp01(float v) { return v < 0.f ? 0.f : (v > 1.f ? 1.f : v); }
inline float SmoothStep(float e0, float e1, float x) {
  const float t = Clamp01((x - e0) / (e1 - e0));
  return t * t * (3.f - 2.f * t);
}

// atan2 to about 1e-5 rad (a minimax polynomial on [0, 1] plus octant folding): the petal
// outlines need far less (1e-5 rad is 0.2 um on a 20 mm petal), and std::atan2 was slow.
inline float FastAtan2(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (mx == 0.f) return 0.f;
  const float a = mn / mx, s = a * a;
  float r = a * (0.9998660f + s * (-0.3302995f + s * (0.1801410f + s * (-0.0851330f + s * 0.0208351f))));
  if (ay > ax) r = 1.57079637f - r;
  if (x < 0.f) r = 3.14159274f - r;
  return y < 0.f ? -r : r;
}

// sin(pi x) for x in [0, 1] (Bhaskara's rational form, error < 0.002): for leaf outlines.
inline float SinPiUnit(float x) {
  const float q = x * (1.f - x);
  return 16.f * q / (5.f - 4.f * q);
}

// cos(2 pi t) for any t, from SinPiUnit (error < 0.002).
inline float Cos2Pi(float t) {
  float u = t + 0.25f;  // cos(2 pi t) = sin(2 pi (t + 1/4))
  u -= std::floor(u);   // [0, 1)
  return u < 0.5f ? SinPiUnit(2.f * u) : -SinPiUnit(2.f * u - 1.f);
}

// x^32 by repeated squaring (a fixed shininess for leaf and film highlights).
inline float Pow32(float x) {
  x *= x;
  x *= x;
  x *= x;
  x *= x;
  return x * x;
}

// A rotation + translation in float, applied as R * p + t.
struct Frame3 {
  Vec3 r0, r1, r2;  // rows of R
  Vec3 t;
  Vec3 Apply(const Vec3& p) const { return Vec3(Dot(r0, p), Dot(r1, p), Dot(r2, p)) + t; }
  Vec3 Rotate(const Vec3& v) const { return {Dot(r0, v), Dot(r1, v), Dot(r2, v)}; }
};

// --- Hashing -------------------------------------------------------------------------------

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

inline uint32_t Hash3(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = seed * 0x27d4eb2dU;
  h ^= static_cast<uint32_t>(x) * 0x85ebca6bU;
  h = (h ^ (h >> 15)) * 0xc2b2ae35U;
  h ^= static_cast<uint32_t>(y) * 0x165667b1U;
  h = (h ^ (h >> 13)) * 0x27d4eb2fU;
  return h ^ (h >> 16);
}

// Uniform in [0, 1) from a lattice point.
inline float HashUnit(int32_t x, int32_t y, uint32_t seed) {
  return static_cast<float>(Hash3(x, y, seed) >> 8) * (1.f / 16777216.f);
}

// --- Value noise -------------------------------------------------------------------------

// Lattice values for ValueNoise: a fixed 256 x 256 table of uniform values (a constant of the
// code, not state), wrapped, with the seed choosing an offset into it.
class NoiseLattice {
 public:
  static const NoiseLattice& Get() {
    static const NoiseLattice lattice;
    return lattice;
  }
  float At(int32_t x, int32_t y) const {
    return values_[(static_cast<uint32_t>(y) & 255u) << 8 | (static_cast<uint32_t>(x) & 255u)];
  }

 private:
  NoiseLattice() {
    for (uint32_t i = 0; i < 65536u; ++i) values_[i] = HashUnit(static_cast<int32_t>(i & 255u), static_cast<int32_t>(i >> 8), 0x5eedu);
  }
  float values_[65536];
};

// Smooth 2D value noise in [0, 1); `seed` selects an independent field (repeats every 256
// lattice cells, far beyond any texture's extent at the scales used).
inline float ValueNoise(float x, float y, uint32_t seed) {
  const NoiseLattice& lattice = NoiseLattice::Get();
  const float fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<int32_t>(fx) + static_cast<int32_t>((seed * 37u) & 255u);
  const auto iy = static_cast<int32_t>(fy) + static_cast<int32_t>(((seed >> 8) * 91u + seed * 13u) & 255u);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3.f - 2.f * tx);
  ty = ty * ty * (3.f - 2.f * ty);
  const float a = lattice.At(ix, iy), b = lattice.At(ix + 1, iy);
  const float c = lattice.At(ix, iy + 1), d = lattice.At(ix + 1, iy + 1);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

// Fractal sum of `octaves` noise layers, in [0, 1).
inline float Fbm(float x, float y, uint32_t seed, int octaves) {
  float sum = 0.f, amp = 0.5f, norm = 0.f;
  for (int i = 0; i < octaves; ++i) {
    sum += amp * ValueNoise(x, y, seed + 101u * static_cast<uint32_t>(i));
    norm += amp;
    amp *= 0.5f;
    x = x * 2.03f + 17.1f;
    y = y * 2.03f + 5.7f;
  }
  return sum / norm;
}

// --- Scene random numbers ----------------------------------------------------------------

// Deterministic generator for scene generation (splitmix64 stream).
class SceneRng {
 public:
  explicit SceneRng(uint64_t seed) : state_(SplitMix64(seed ^ 0xA5A5F00DCAFEull)) {}
  uint64_t Next() {
    state_ += 0x9E3779B97F4A7C15ull;
    return SplitMix64(state_);
  }
  double Unit() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  int Int(int lo, int hi) {  // inclusive
    return lo + static_cast<int>(Next() % static_cast<uint64_t>(hi - lo + 1));
  }
  bool Chance(double p) { return Unit() < p; }
  double Normal() {
    const double u1 = std::max(Unit(), 1e-300), u2 = Unit();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // Uniform direction on the unit sphere.
  Eigen::Vector3d Direction() {
    const double z = Uniform(-1.0, 1.0), a = Uniform(0.0, 6.283185307179586);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {r * std::cos(a), r * std::sin(a), z};
  }

 private:
  uint64_t state_;
};

}  // namespace anthesis::robot::sim::internal
