// Light: the sun's shadow map (an orthographic depth map ray-cast along the sun direction,
// filtered for soft shadow edges) and the surface shading (procedural textures of petals,
// leaves, soil and backdrop; sun, sky and bounce light; translucency of thin petals and leaves).
#pragma once

#include <vector>

#include "robot/sim/internal/scene_geometry.h"
#include "robot/sim/internal/sim_math.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim::internal {

class ShadowMap {
 public:
  // Covers the sun-facing footprint of the plants and the board with about `size` texels along
  // its longer side. No casters or no sun: an empty map (everything lit).
  static ShadowMap Build(const CompiledScene& scene, const Vec3& direction_to_sun, int size,
                         float softness_mm, int threads);

  // Share of the sun reaching point `p` (world) on a surface with unit normal `n`, in [0, 1].
  float Lit(const Vec3& p, const Vec3& n) const;

 private:
  Vec3 lu_, lv_, lw_;  // light frame; lw_ = direction the light travels
  float u0_ = 0.f, v0_ = 0.f, texel_ = 1.f, d0_ = 0.f;
  int nu_ = 0, nv_ = 0;
  int pcf_radius_ = 1;
  std::vector<float> depth_;  // distance along lw_ from the plane d = d0_, +inf where clear
};

struct ShadeContext {
  const CompiledScene* scene = nullptr;
  const ShadowMap* shadows = nullptr;
  Vec3 to_sun;        // unit
  Vec3 sun;           // r, g, b irradiance
  Vec3 sky;
  Vec3 ground_bounce;
  float translucency = 0.3f;
  Vec3 sky_zenith;
  Vec3 sky_horizon;

  static ShadeContext FromWorld(const CompiledScene& scene, const ShadowMap& shadows);
};

// Linear (r, g, b) radiance leaving the hit point towards the viewer along `dir`.
Vec3 Shade(const ShadeContext& ctx, const Hit& hit, const Vec3& origin, const Vec3& dir);

// Radiance of the sky for a ray that hit nothing.
Vec3 SkyRadiance(const ShadeContext& ctx, const Vec3& dir);

inline Vec3 ToVec(const Rgb& c) { return {c.r, c.g, c.b}; }

}  // namespace anthesis::robot::sim::internal
