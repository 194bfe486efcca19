#include "robot/sim/internal/shading.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "robot/sim/internal/parallel.h"

namespace anthesis::robot::sim::internal {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kBinTexels = 16;

Vec3 Perpendicular(const Vec3& w) {
  const Vec3 helper = std::abs(w.x) < 0.8f ? Vec3(1.f, 0.f, 0.f) : Vec3(0.f, 1.f, 0.f);
  return Normalized(Cross(helper, w));
}

float Fract(float x) { return x - std::floor(x); }

}  // namespace

ShadowMap ShadowMap::Build(const CompiledScene& scene, const Vec3& direction_to_sun, int size,
                           float softness_mm, int threads) {
  ShadowMap map;
  map.lw_ = Normalized(-direction_to_sun);
  map.lu_ = Perpendicular(map.lw_);
  map.lv_ = Cross(map.lw_, map.lu_);

  std::vector<int> casters;
  float u_lo = kInf, u_hi = -kInf, v_lo = kInf, v_hi = -kInf, d_lo = kInf;
  for (int i = 0; i < static_cast<int>(scene.prims.size()); ++i) {
    const Prim& p = scene.prims[static_cast<size_t>(i)];
    if (!p.casts_shadow || p.bound_radius <= 0.f) continue;
    casters.push_back(i);
    d_lo = std::min(d_lo, Dot(p.bound_centre, map.lw_) - p.bound_radius);
    if (!p.shadow_footprint) continue;
    const float u = Dot(p.bound_centre, map.lu_), v = Dot(p.bound_centre, map.lv_);
    u_lo = std::min(u_lo, u - p.bound_radius);
    u_hi = std::max(u_hi, u + p.bound_radius);
    v_lo = std::min(v_lo, v - p.bound_radius);
    v_hi = std::max(v_hi, v + p.bound_radius);
  }
  if (casters.empty() || !(u_hi > u_lo) || size < 8) return map;  // nothing casts: all lit

  map.texel_ = std::max(u_hi - u_lo, v_hi - v_lo) / static_cast<float>(size);
  map.u0_ = u_lo;
  map.v0_ = v_lo;
  map.d0_ = d_lo - 1.f;
  map.nu_ = static_cast<int>(std::ceil((u_hi - u_lo) / map.texel_)) + 1;
  map.nv_ = static_cast<int>(std::ceil((v_hi - v_lo) / map.texel_)) + 1;
  map.pcf_radius_ =
      std::clamp(static_cast<int>(std::lround(softness_mm / (2.f * map.texel_))), 0, 1);

  // Bin the casters by their circles in light space, nearest to the sun first.
  const int nbu = (map.nu_ + kBinTexels - 1) / kBinTexels;
  const int nbv = (map.nv_ + kBinTexels - 1) / kBinTexels;
  std::vector<std::vector<Candidate>> bins(static_cast<size_t>(nbu * nbv));
  const float bin_size = map.texel_ * kBinTexels;
  for (int prim : casters) {
    const Prim& p = scene.prims[static_cast<size_t>(prim)];
    const float u = Dot(p.bound_centre, map.lu_) - map.u0_;
    const float v = Dot(p.bound_centre, map.lv_) - map.v0_;
    const float near = Dot(p.bound_centre, map.lw_) - p.bound_radius - map.d0_;
    const int bu0 = std::max(0, static_cast<int>(std::floor((u - p.bound_radius) / bin_size)));
    const int bu1 = std::min(nbu - 1, static_cast<int>(std::floor((u + p.bound_radius) / bin_size)));
    const int bv0 = std::max(0, static_cast<int>(std::floor((v - p.bound_radius) / bin_size)));
    const int bv1 = std::min(nbv - 1, static_cast<int>(std::floor((v + p.bound_radius) / bin_size)));
    for (int bv = bv0; bv <= bv1; ++bv) {
      for (int bu = bu0; bu <= bu1; ++bu) {
        bins[static_cast<size_t>(bv * nbu + bu)].push_back({prim, near});
      }
    }
  }
  for (auto& bin : bins) {
    std::sort(bin.begin(), bin.end(), [](const Candidate& a, const Candidate& b) {
      return a.near < b.near || (a.near == b.near && a.prim < b.prim);
    });
  }

  map.depth_.assign(static_cast<size_t>(map.nu_) * static_cast<size_t>(map.nv_), kInf);
  ParallelFor(map.nv_, threads, [&](int iv, int) {
    const int bv = iv / kBinTexels;
    for (int iu = 0; iu < map.nu_; ++iu) {
      const auto& bin = bins[static_cast<size_t>(bv * nbu + iu / kBinTexels)];
      if (bin.empty()) continue;
      const float u = map.u0_ + (static_cast<float>(iu) + 0.5f) * map.texel_;
      const float v = map.v0_ + (static_cast<float>(iv) + 0.5f) * map.texel_;
      const Vec3 origin = map.lu_ * u + map.lv_ * v + map.lw_ * map.d0_;
      Hit hit;
      int unused_flowers[1], unused_count = 0;
      TraceCandidates(scene, nullptr, 0, bin.data(), static_cast<int>(bin.size()), origin, map.lw_,
                      0.f, false, &hit, unused_flowers, &unused_count);
      map.depth_[static_cast<size_t>(iv) * static_cast<size_t>(map.nu_) + static_cast<size_t>(iu)] =
          hit.t;
    }
  });
  return map;
}

float ShadowMap::Lit(const Vec3& p, const Vec3& n) const {
  if (nu_ == 0) return 1.f;
  const float fx = (Dot(p, lu_) - u0_) / texel_ - 0.5f;
  const float fy = (Dot(p, lv_) - v0_) / texel_ - 0.5f;
  const float pd = Dot(p, lw_) - d0_;
  const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  const int r = pcf_radius_;
  if (ix + r + 1 < 0 || iy + r + 1 < 0 || ix - r >= nu_ || iy - r >= nv_) return 1.f;
  const float ax = fx - static_cast<float>(ix), ay = fy - static_cast<float>(iy);
  // Slope-scaled bias: grazing surfaces span more depth within one texel.
  const float c = std::max(std::abs(Dot(n, lw_)), 0.2f);
  const float tan_angle = std::min(std::sqrt(std::max(0.f, 1.f - c * c)) / c, 5.f);
  const float limit = pd - texel_ * (1.2f + tan_angle) - 0.3f;  // lit where depth >= limit
  // Percentage-closer filtering over (2r + 2)^2 texels with tent weights.
  const int taps = 2 * r + 2;
  float wx[8], wy[8];
  for (int j = 0; j < taps; ++j) wx[j] = wy[j] = 1.f;
  wx[0] = 1.f - ax;
  wx[taps - 1] = ax;
  wy[0] = 1.f - ay;
  wy[taps - 1] = ay;
  const int x0 = ix - r, y0 = iy - r;
  const bool inside = x0 >= 0 && y0 >= 0 && x0 + taps <= nu_ && y0 + taps <= nv_;
  if (inside) {
    // Most points are far from any shadow edge: when the block's corners and centre agree, take
    // that answer without the full filter (the block is at most 4 x 4 texels, so only a shadow
    // thinner than a texel could slip between the samples).
    auto lit_at = [&](int jx, int jy) {
      return depth_[static_cast<size_t>(y0 + jy) * static_cast<size_t>(nu_) + static_cast<size_t>(x0 + jx)] >= limit;
    };
    const int e = taps - 1, mid = taps / 2;
    const bool first = lit_at(0, 0);
    if (lit_at(e, 0) == first && lit_at(0, e) == first && lit_at(e, e) == first &&
        lit_at(mid, mid) == first && lit_at(mid - 1, mid - 1) == first) {
      return first ? 1.f : 0.f;
    }
  }
  float sum = 0.f;
  for (int jy = 0; jy < taps; ++jy) {
    const int y = y0 + jy;
    float row = 0.f;
    if (inside) {
      const float* d = &depth_[static_cast<size_t>(y) * static_cast<size_t>(nu_) + static_cast<size_t>(x0)];
      for (int jx = 0; jx < taps; ++jx) row += d[jx] >= limit ? wx[jx] : 0.f;
    } else {
      for (int jx = 0; jx < taps; ++jx) {
        const int x = x0 + jx;
        const bool in = x >= 0 && y >= 0 && x < nu_ && y < nv_;
        const float depth =
            in ? depth_[static_cast<size_t>(y) * static_cast<size_t>(nu_) + static_cast<size_t>(x)] : kInf;
        row += depth >= limit ? wx[jx] : 0.f;
      }
    }
    sum += row * wy[jy];
  }
  const float total = static_cast<float>((taps - 1) * (taps - 1));  // sum of the tent weights
  return std::min(1.f, sum / total);
}

ShadeContext ShadeContext::FromWorld(const CompiledScene& scene, const ShadowMap& shadows) {
  const Lighting& light = scene.world->lighting;
  ShadeContext ctx;
  ctx.scene = &scene;
  ctx.shadows = &shadows;
  ctx.to_sun = Normalized(Vec3(light.direction_to_sun_in_world));
  ctx.sun = ToVec(light.sun);
  ctx.sky = ToVec(light.sky);
  ctx.ground_bounce = ToVec(light.ground_bounce);
  ctx.translucency = static_cast<float>(light.translucency);
  ctx.sky_zenith = ToVec(light.sky_zenith);
  ctx.sky_horizon = ToVec(light.sky_horizon);
  return ctx;
}

Vec3 SkyRadiance(const ShadeContext& ctx, const Vec3& dir) {
  const float up = Clamp01(dir.z * 1.4f + 0.25f);
  Vec3 sky = Lerp(ctx.sky_horizon, ctx.sky_zenith, up);
  const float toward_sun = std::max(0.f, Dot(dir, ctx.to_sun));
  const float glow = toward_sun * toward_sun;
  return sky + ctx.sun * (0.25f * glow * glow * glow * glow);
}

namespace {

struct Surface {
  Vec3 albedo;
  float thin = 0.f;       // translucency weight (petals, leaves)
  float specular = 0.f;   // Blinn-Phong strength (exponent 32)
  float occlusion = 1.f;  // ambient occlusion
  bool unshadowed = false;  // far scenery outside the shadow map
};

Surface FlowerSurface(const ShadeContext& ctx, const Prim& prim, const Hit& hit, const Vec3& p,
                      Vec3* normal) {
  const FlowerPrim& f = ctx.scene->flowers[static_cast<size_t>(prim.index)];
  const Flower& flower = ctx.scene->world->flowers[static_cast<size_t>(f.flower_index)];
  Surface s;
  if (hit.sub == 254) {  // receptacle under a chrysanthemum head
    s.albedo = Vec3(0.08f, 0.16f, 0.04f) * (0.8f + 0.4f * ValueNoise(hit.s0, hit.s1, f.seed));
    return s;
  }
  if (hit.part == Part::kPetal) {
    const float rho = hit.s0, across = hit.s1;
    const int k = static_cast<int>(hit.s2);
    const float jitter = 0.92f + 0.16f * HashUnit(k, 3, f.seed);
    const Vec3 base = ToVec(flower.petal_color);
    const Vec3 tangent = Normalized(Cross(f.w, p - f.base));
    if (!f.chrysanthemum) {
      const float throat = SmoothStep(0.5f, 0.0f, rho) * 0.7f;
      Vec3 albedo = Lerp(base, Mul(base, Vec3(0.95f, 0.72f, 0.3f)) + Vec3(0.f, 0.02f, 0.f), throat);
      const float veins = 0.5f + 0.5f * std::cos(across * 9.f + 3.f * ValueNoise(rho * 6.f, static_cast<float>(k), f.seed));
      const float wrinkle = Fbm(rho * 10.f, across * 3.f + static_cast<float>(k) * 7.f, f.seed + 5u, 3);
      const float edge = 1.f - 0.12f * SmoothStep(0.75f, 1.f, std::abs(across));
      s.albedo = albedo * (jitter * (0.9f + 0.1f * veins) * (0.86f + 0.28f * wrinkle) * edge);
      *normal = Normalized(*normal + tangent * (0.18f * std::sin(across * 7.f)));
      s.occlusion = 0.7f + 0.3f * Clamp01(rho * 1.5f);
    } else {
      const float throat = SmoothStep(0.3f, 0.0f, rho) * 0.5f;
      Vec3 albedo = Lerp(base, Mul(base, Vec3(0.88f, 0.92f, 0.55f)), throat);
      const float streak = 0.95f + 0.05f * std::cos(across * 9.4f);
      const float speck = 0.93f + 0.1f * ValueNoise(rho * 14.f, across * 2.f + static_cast<float>(k) * 3.f, f.seed);
      s.albedo = albedo * (jitter * streak * speck);
      *normal = Normalized(*normal + tangent * (0.45f * across));
      s.occlusion = 0.75f + 0.25f * Clamp01(rho * 2.f);
    }
    s.thin = 1.f;
    return s;
  }
  const Vec3 base = ToVec(flower.centre_color);
  const float x = hit.s0, y = hit.s1;
  if (hit.part == Part::kPistil) {
    const float theta = std::atan2(y, x);
    const float lobes = 0.78f + 0.22f * std::abs(std::cos(1.5f * theta));
    const float bumps = 0.75f + 0.4f * ValueNoise(x / 0.6f + 40.f, y / 0.6f, f.seed + 9u);
    s.albedo = base * (lobes * bumps);
    s.occlusion = 0.9f;
  } else {
    const float r = std::sqrt(x * x + y * y) / f.centre_rx;
    const float florets = 0.62f + 0.5f * ValueNoise(x / 0.55f + 80.f, y / 0.55f, f.seed + 13u);
    const Vec3 albedo = Lerp(base, Vec3(0.32f, 0.42f, 0.06f), SmoothStep(0.4f, 0.05f, r) * 0.55f);
    s.albedo = albedo * florets;
  }
  return s;
}

Surface LeafSurface(const ShadeContext& ctx, const Prim& prim, const Hit& hit, bool back,
                    Vec3* normal) {
  const LeafPrim& leaf = ctx.scene->leaves[static_cast<size_t>(prim.index)];
  Surface s;
  const float a = hit.s0, b = hit.s1, ab = std::abs(b);
  Vec3 albedo = ToVec(prim.color);
  const float midrib_width = 0.8f + 0.012f * std::max(0.f, leaf.length - a);
  float vein = 1.f;
  if (ab < midrib_width) {
    vein = 1.3f;
  } else if (hit.s2 < 0.92f) {
    const float q = Fract((a - 1.3f * ab) / (leaf.length * 0.13f));
    if (q < 0.05f) vein = 1.14f;
  }
  const float fine = Fbm(a / 7.f, b / 7.f, leaf.seed, 2);
  const float mottle = ValueNoise(a / 28.f, b / 28.f, leaf.seed + 3u);
  albedo = albedo * (vein * (0.8f + 0.4f * fine) * (0.85f + 0.3f * mottle));
  if (vein > 1.f) albedo = albedo + Vec3(0.02f, 0.025f, 0.0f);
  if (back) {
    albedo = albedo * 0.75f + Vec3(0.035f, 0.05f, 0.03f);
  } else {
    s.specular = 0.05f;
  }
  // The blade is cupped along the midrib: tilt the normal across it.
  *normal = Normalized(*normal + leaf.side * (0.35f * (b / leaf.half_width)));
  s.albedo = albedo;
  s.thin = 1.f;
  s.occlusion = leaf.occlusion;
  return s;
}

Surface GroundSurface(const ShadeContext& ctx, const Hit& hit) {
  const Ground& g = ctx.scene->world->ground;
  const auto seed = static_cast<uint32_t>(SplitMix64(g.texture_seed));
  const float x = hit.s0, y = hit.s1;
  Surface s;
  const Vec3 base = ToVec(g.color);
  switch (g.kind) {
    case GroundKind::kSoil: {
      const float broad = Fbm(x / 120.f, y / 120.f, seed, 2);
      const float clods = Fbm(x / 9.f, y / 9.f, seed + 7u, 2);
      Vec3 albedo = base * ((0.65f + 0.7f * broad) * (0.6f + 0.8f * clods));
      // Sparse weeds where the broad field is high and the clods agree.
      const float weeds = broad * 0.6f + clods * 0.4f;
      if (weeds > 0.7f) albedo = Lerp(albedo, Vec3(0.05f, 0.12f, 0.03f), SmoothStep(0.7f, 0.8f, weeds));
      s.albedo = albedo;
      break;
    }
    case GroundKind::kMulch: {
      const float dust = Fbm(x / 60.f, y / 60.f, seed, 3);
      s.albedo = base * (0.7f + 0.6f * dust) + Vec3(0.02f, 0.018f, 0.015f) * SmoothStep(0.6f, 0.9f, dust);
      s.specular = 0.25f;
      break;
    }
    case GroundKind::kLabFloor:
      s.albedo = base * (0.92f + 0.16f * ValueNoise(x / 50.f, y / 50.f, seed));
      break;
  }
  return s;
}

Surface BackdropSurface(const ShadeContext& ctx, const Hit& hit) {
  const Backdrop& bd = *ctx.scene->world->backdrop;
  const auto seed = static_cast<uint32_t>(SplitMix64(bd.texture_seed));
  const float x = hit.s0, y = hit.s1;
  const Vec3 base = ToVec(bd.color);
  Surface s;
  s.unshadowed = true;
  const auto brightness = static_cast<float>(bd.brightness);
  switch (bd.kind) {
    case BackdropKind::kFoliage: {
      // Out-of-focus canopy: soft blotches of leaf greens with darker holes and sky gaps.
      const float n = Fbm(x / 70.f, y / 70.f, seed, 3);
      const float gap = ValueNoise(x / 160.f + 9.f, y / 160.f, seed + 5u);
      Vec3 albedo = Lerp(base * 0.35f, base * 1.25f, SmoothStep(0.3f, 0.7f, n));
      if (gap > 0.72f) {
        const float w = SmoothStep(0.72f, 0.8f, gap) * SmoothStep(0.35f, 0.6f, n);
        albedo = Lerp(albedo, Vec3(0.75f, 0.78f, 0.8f) * brightness, w);
      }
      s.albedo = albedo;
      break;
    }
    case BackdropKind::kGreenhouse: {
      const float film = 0.75f + 0.25f * Fbm(x / 300.f, y / 300.f, seed, 3);
      Vec3 albedo = base * (film * brightness);
      const float post = std::abs(Fract(x / 1500.f) - 0.5f);
      const float bar = std::abs(Fract(y / 900.f) - 0.5f);
      if (post < 0.02f || bar < 0.015f) albedo = Vec3(0.12f, 0.12f, 0.13f);
      s.albedo = albedo;
      break;
    }
    case BackdropKind::kLabWall:
      s.albedo = base * (0.94f + 0.12f * ValueNoise(x / 80.f, y / 80.f, seed));
      break;
  }
  return s;
}

}  // namespace

Vec3 Shade(const ShadeContext& ctx, const Hit& hit, const Vec3& origin, const Vec3& dir) {
  if (hit.prim < 0) return SkyRadiance(ctx, dir);
  const Prim& prim = ctx.scene->prims[static_cast<size_t>(hit.prim)];
  const Vec3 p = origin + dir * hit.t;
  const bool back = Dot(hit.normal, dir) > 0.f;
  Vec3 n = back ? -hit.normal : hit.normal;
  Surface s;
  switch (prim.kind) {
    case PrimKind::kFlower:
      s = FlowerSurface(ctx, prim, hit, p, &n);
      break;
    case PrimKind::kLeaf:
      s = LeafSurface(ctx, prim, hit, back, &n);
      break;
    case PrimKind::kStem: {
      const StemPrim& st = ctx.scene->stems[static_cast<size_t>(prim.index)];
      const float grain = ValueNoise(hit.s0 / 5.f, static_cast<float>(st.stem_index), 77u);
      s.albedo = ToVec(prim.color) * (st.structure ? 1.f : 0.85f + 0.3f * grain);
      s.specular = st.structure ? 0.2f : 0.03f;
      break;
    }
    case PrimKind::kBoard:
      s.albedo = hit.sub == 1 ? Vec3(0.035f, 0.035f, 0.035f) : Vec3(0.78f, 0.78f, 0.76f);
      break;
    case PrimKind::kBackdrop:
      s = BackdropSurface(ctx, hit);
      break;
    case PrimKind::kGround:
      s = GroundSurface(ctx, hit);
      break;
  }
  // Keep the shading normal on the viewer's side after perturbation.
  if (Dot(n, dir) > 0.f) n = Normalized(n - dir * (2.f * Dot(n, dir)));

  const float ndl = Dot(n, ctx.to_sun);
  float lit = 1.f;
  if (!s.unshadowed && (ndl > 0.f || s.thin > 0.f)) lit = ctx.shadows->Lit(p, n);
  const Vec3 ambient = (ctx.sky * (0.5f + 0.5f * n.z) + ctx.ground_bounce * (0.5f - 0.5f * n.z)) *
                       s.occlusion;
  Vec3 light = ambient + ctx.sun * (std::max(ndl, 0.f) * lit);
  Vec3 radiance = Mul(s.albedo, light);
  if (s.thin > 0.f && ndl < 0.f) {
    // Light through a thin petal or leaf lit from behind, tinted by its own colour.
    const Vec3 tint = Mul(s.albedo, s.albedo + Vec3(0.3f, 0.3f, 0.3f)) * 1.6f;
    radiance += Mul(tint, ctx.sun) * (-ndl * lit * ctx.translucency * s.thin);
  }
  if (s.specular > 0.f && ndl > 0.f && lit > 0.f) {
    const Vec3 h = Normalized(ctx.to_sun - dir);
    const float nh = std::max(0.f, Dot(n, h));
    radiance += ctx.sun * (s.specular * lit * Pow32(nh));
  }
  return radiance;
}

}  // namespace anthesis::robot::sim::internal
