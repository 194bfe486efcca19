#include "robot/sim/internal/scene_geometry.h"

#include <algorithm>
#include <cmath>

namespace anthesis::robot::sim::internal {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kTwoPi = 6.28318530717959f;

Vec3 AnyPerpendicular(const Vec3& w) {
  const Vec3 helper = std::abs(w.x) < 0.8f ? Vec3(1.f, 0.f, 0.f) : Vec3(0.f, 1.f, 0.f);
  return Normalized(Cross(helper, w));
}

FlowerPrim CompileFlower(const Flower& f, int index) {
  FlowerPrim p;
  p.w = Normalized(Vec3(f.axis_in_world));
  p.u = AnyPerpendicular(p.w);
  p.v = Cross(p.w, p.u);
  p.base = Vec3(f.BaseInWorld());
  p.radius = static_cast<float>(f.petal_radius_mm);
  p.layers = std::clamp(f.petal_layers, 1, kMaxPetalLayers);
  p.petals = std::max(3, f.petals_per_layer);
  p.phase = static_cast<float>(f.petal_phase_rad);
  p.half_width = static_cast<float>(f.petal_width_ratio * f.petal_radius_mm);
  p.chrysanthemum = f.species == vision::Species::kChrysanthemum;
  const float ring_height = static_cast<float>(f.pistil_height_mm + f.ring_offset_mm);
  for (int l = 0; l < p.layers; ++l) {
    // Inner whorls are shorter and more upright, so they show through the gaps of the outer one.
    const float length = p.radius * (1.f - 0.14f * static_cast<float>(l));
    const float height = ring_height * (1.f + 0.5f * static_cast<float>(l));
    p.layer_length[l] = length;
    p.layer_curvature[l] = height / (length * length);
    p.layer_phase[l] = p.phase + static_cast<float>(l) * (kPi / static_cast<float>(p.petals)) +
                       0.21f * static_cast<float>(l);
  }
  if (p.chrysanthemum) {
    p.centre_rx = static_cast<float>(f.centre_radius_mm);
    p.centre_rz = static_cast<float>(f.centre_half_height_mm);
    p.centre_height = static_cast<float>(f.pistil_height_mm) - p.centre_rz;  // apex = A
    p.inner_radius = 0.8f * p.centre_rx;
    p.fused_radius = 0.f;
  } else {
    p.centre_rx = static_cast<float>(f.centre_radius_mm);
    p.centre_rz = p.centre_rx;
    p.centre_height = static_cast<float>(f.pistil_height_mm);  // sphere centre = A
    p.inner_radius = 0.f;
    p.fused_radius = p.radius * (1.f - static_cast<float>(f.petal_notch)) * 0.8f;
  }
  p.seed = static_cast<uint32_t>(SplitMix64(f.texture_seed));
  p.flower_index = index;
  p.petal_length.resize(static_cast<size_t>(p.layers * p.petals));
  p.petal_half_width.resize(p.petal_length.size());
  for (int l = 0; l < p.layers; ++l) {
    for (int k = 0; k < p.petals; ++k) {
      const size_t i = static_cast<size_t>(l * p.petals + k);
      p.petal_length[i] = p.layer_length[l] * (1.f - 0.13f * HashUnit(k, l, p.seed));
      p.petal_half_width[i] = p.half_width * (0.85f + 0.3f * HashUnit(k, l + 17, p.seed));
    }
  }
  return p;
}

// Petal membership on layer `l` at polar (r, phi); fills the texture coordinates.
bool InPetal(const FlowerPrim& f, int l, float r, float phi, Hit* hit) {
  const float spacing = kTwoPi / static_cast<float>(f.petals);
  const float rel = phi - f.layer_phase[l];
  const float k0 = std::nearbyint(rel / spacing);
  float best_e = 1e30f, best_across = 0.f, best_radial = 0.f;
  int best_k = 0;
  for (int dk = -1; dk <= 1; ++dk) {
    const float k = k0 + static_cast<float>(dk);
    float dphi = rel - k * spacing;
    dphi -= kTwoPi * std::nearbyint(dphi / kTwoPi);
    int kk = static_cast<int>(k) % f.petals;
    if (kk < 0) kk += f.petals;
    const size_t i = static_cast<size_t>(l * f.petals + kk);
    const float length = f.petal_length[i];
    const float half_width = f.petal_half_width[i];
    const float r_start = f.inner_radius;
    const float rc = 0.5f * (r_start + length);
    const float a = 0.5f * (length - r_start);
    const float across = r * dphi / half_width;
    const float radial = (r - rc) / a;
    const float e = radial * radial + across * across;
    if (e < best_e) {
      best_e = e;
      best_k = kk;
      best_across = across;
      best_radial = (r - r_start) / (length - r_start);
    }
  }
  if (best_e > 1.f && r >= f.fused_radius) return false;
  hit->sub = static_cast<uint8_t>(1 + (l * 61 + best_k) % 250);
  hit->s0 = best_radial;
  hit->s1 = std::clamp(best_across, -1.f, 1.f);
  hit->s2 = static_cast<float>(best_k + 100 * l);
  return true;
}

bool IntersectFlower(const FlowerPrim& f, const Prim& prim, const Vec3& o, const Vec3& d,
                     float t_min, Hit* hit) {
  // Bounding sphere first: most rays that reach here miss the flower.
  const Vec3 oc = o - prim.bound_centre;
  const float b = Dot(oc, d);
  const float c = Dot(oc, oc) - prim.bound_radius * prim.bound_radius;
  const float disc = b * b - c;
  if (disc < 0.f) return false;
  const float sq = std::sqrt(disc);
  if (-b + sq <= t_min || -b - sq >= hit->t) return false;

  const Vec3 rel = o - f.base;
  const Vec3 lo(Dot(rel, f.u), Dot(rel, f.v), Dot(rel, f.w));
  const Vec3 ld(Dot(d, f.u), Dot(d, f.v), Dot(d, f.w));
  float best = hit->t;
  bool found = false;
  Hit local;

  // Centre part: stigma sphere or stamen-disc ellipsoid.
  {
    const Vec3 eo(lo.x / f.centre_rx, lo.y / f.centre_rx, (lo.z - f.centre_height) / f.centre_rz);
    const Vec3 ed(ld.x / f.centre_rx, ld.y / f.centre_rx, ld.z / f.centre_rz);
    const float qa = Dot(ed, ed), qb = Dot(eo, ed), qc = Dot(eo, eo) - 1.f;
    const float qd = qb * qb - qa * qc;
    if (qd >= 0.f) {
      const float t = (-qb - std::sqrt(qd)) / qa;
      if (t > t_min && t < best) {
        const Vec3 p = lo + ld * t;
        best = t;
        found = true;
        // The lower half of a chrysanthemum's disc is the green receptacle under the petals
        // (seen from behind): part of the flower head, but not stamen.
        const bool receptacle = f.chrysanthemum && p.z < f.centre_height;
        local.part = receptacle ? Part::kPetal : (f.chrysanthemum ? Part::kStamen : Part::kPistil);
        local.sub = receptacle ? 254 : 255;
        local.s0 = p.x;
        local.s1 = p.y;
        local.s2 = p.z - f.centre_height;
        const Vec3 n_local(p.x / (f.centre_rx * f.centre_rx), p.y / (f.centre_rx * f.centre_rx),
                           (p.z - f.centre_height) / (f.centre_rz * f.centre_rz));
        local.normal = Normalized(f.u * n_local.x + f.v * n_local.y + f.w * n_local.z);
      }
    }
  }

  // Petal whorls: paraboloid cups h = c r^2, cut to the petal outlines.
  for (int l = 0; l < f.layers; ++l) {
    const float cv = f.layer_curvature[l];
    const float qa = cv * (ld.x * ld.x + ld.y * ld.y);
    const float qb = 2.f * cv * (lo.x * ld.x + lo.y * ld.y) - ld.z;
    const float qc = cv * (lo.x * lo.x + lo.y * lo.y) - lo.z;
    float roots[2];
    int n_roots = 0;
    if (std::abs(qa) < 1e-9f) {
      if (std::abs(qb) > 1e-9f) roots[n_roots++] = -qc / qb;
    } else {
      const float qd = qb * qb - 4.f * qa * qc;
      if (qd < 0.f) continue;
      const float sq2 = std::sqrt(qd);
      const float q = -0.5f * (qb + (qb >= 0.f ? sq2 : -sq2));
      float t1 = q / qa, t2 = q != 0.f ? qc / q : t1;
      if (t1 > t2) std::swap(t1, t2);
      roots[n_roots++] = t1;
      roots[n_roots++] = t2;
    }
    const float len = f.layer_length[l];
    for (int i = 0; i < n_roots; ++i) {
      const float t = roots[i];
      if (t <= t_min || t >= best) continue;
      const Vec3 p = lo + ld * t;
      const float r2 = p.x * p.x + p.y * p.y;
      if (r2 > len * len || r2 < f.inner_radius * f.inner_radius) continue;
      const float r = std::sqrt(r2);
      Hit candidate;
      if (!InPetal(f, l, r, FastAtan2(p.y, p.x), &candidate)) continue;
      best = t;
      found = true;
      local.part = Part::kPetal;
      local.sub = candidate.sub;
      local.s0 = candidate.s0;
      local.s1 = candidate.s1;
      local.s2 = candidate.s2;
      const Vec3 n_local(-2.f * cv * p.x, -2.f * cv * p.y, 1.f);
      local.normal = Normalized(f.u * n_local.x + f.v * n_local.y + f.w * n_local.z);
      break;  // the nearer root won
    }
  }
  if (!found) return false;
  local.t = best;
  *hit = local;
  return true;
}

bool IntersectLeaf(const LeafPrim& leaf, const Vec3& o, const Vec3& d, float t_min, Hit* hit) {
  const float denom = Dot(d, leaf.normal);
  if (std::abs(denom) < 1e-7f) return false;
  const float t = Dot(leaf.base - o, leaf.normal) / denom;
  if (t <= t_min || t >= hit->t) return false;
  const Vec3 p = o + d * t - leaf.base;
  const float a = Dot(p, leaf.tip), b = Dot(p, leaf.side);
  const float x = a / leaf.length;
  const float y = std::abs(b) / leaf.half_width;
  float profile;
  if (leaf.palmate) {
    // Broad rounded blade whose base lobes reach a little behind the petiole (cordate).
    const float xs = (x + 0.1f) * (1.f / 1.1f);
    if (xs <= 0.f || xs >= 1.f) return false;
    profile = std::sqrt(SinPiUnit(xs)) *
              (1.f - leaf.lobe_depth * (0.5f - 0.5f * Cos2Pi(static_cast<float>(leaf.lobes) * xs)));
    if (x < 0.04f && y < (0.04f - x) * 4.f) return false;  // sinus at the petiole
  } else {
    if (x <= 0.f || x >= 1.f) return false;
    const float s = SinPiUnit(x);
    profile = std::sqrt(s) * std::sqrt(std::sqrt(s)) *
              (1.f - leaf.lobe_depth *
                         (0.5f - 0.5f * Cos2Pi((static_cast<float>(leaf.lobes) + 0.5f) * x - 0.0955f)));
  }
  if (y > profile) return false;
  hit->t = t;
  hit->part = Part::kLeaf;
  hit->sub = 0;
  hit->s0 = a;
  hit->s1 = b;
  hit->s2 = profile > 0.f ? y / profile : 0.f;
  hit->normal = leaf.normal;
  return true;
}

bool IntersectStem(const StemPrim& s, const Vec3& o, const Vec3& d, float t_min, Hit* hit) {
  const Vec3 ba = s.b - s.a;
  const Vec3 oa = o - s.a;
  const float baba = Dot(ba, ba), bard = Dot(ba, d), baoa = Dot(ba, oa), rdoa = Dot(d, oa),
              oaoa = Dot(oa, oa);
  const float r2 = s.radius * s.radius;
  const float qa = baba - bard * bard;
  float t = -1.f;
  Vec3 normal;
  float along = 0.f;
  bool body = false;
  if (qa > 1e-6f * baba) {
    const float qb = baba * rdoa - baoa * bard;
    const float qc = baba * oaoa - baoa * baoa - r2 * baba;
    const float h = qb * qb - qa * qc;
    if (h < 0.f) return false;
    const float tb = (-qb - std::sqrt(h)) / qa;
    const float y = baoa + tb * bard;
    if (y > 0.f && y < baba) {
      t = tb;
      along = y / baba;
      normal = (oa + d * tb - ba * (y / baba)) * (1.f / s.radius);
      body = true;
    }
  }
  if (!body) {
    // Round ends: the sphere at whichever end the ray passes.
    for (int end = 0; end < 2; ++end) {
      const Vec3 oc = end == 0 ? oa : o - s.b;
      const float cb = Dot(d, oc), cc = Dot(oc, oc) - r2;
      const float h = cb * cb - cc;
      if (h <= 0.f) continue;
      const float tc = -cb - std::sqrt(h);
      if (tc > t_min && (t < 0.f || tc < t)) {
        t = tc;
        along = end == 0 ? 0.f : 1.f;
        normal = (oc + d * tc) * (1.f / s.radius);
      }
    }
  }
  if (!(t > t_min) || t >= hit->t) return false;
  hit->t = t;
  hit->part = s.structure ? Part::kStructure : Part::kStem;
  hit->sub = 0;
  hit->s0 = s.start_along + along * std::sqrt(baba);
  hit->s1 = 0.f;
  hit->s2 = 0.f;
  hit->normal = Normalized(normal);
  return true;
}

bool IntersectPlane(const PlanePrim& pl, PrimKind kind, const Vec3& o, const Vec3& d, float t_min,
                    Hit* hit) {
  const float denom = Dot(d, pl.normal);
  if (std::abs(denom) < 1e-7f) return false;
  const float t = Dot(pl.origin - o, pl.normal) / denom;
  if (t <= t_min || t >= hit->t) return false;
  const Vec3 p = o + d * t - pl.origin;
  const float x = Dot(p, pl.ax), y = Dot(p, pl.ay);
  if (x < pl.x0 || x > pl.x1 || y < pl.y0 || y > pl.y1) return false;
  hit->t = t;
  hit->s0 = x;
  hit->s1 = y;
  hit->s2 = 0.f;
  hit->normal = pl.normal;
  if (kind == PrimKind::kBoard) {
    hit->part = Part::kChessboard;
    if (x >= pl.sq_x0 && x < pl.sq_x1 && y >= pl.sq_y0 && y < pl.sq_y1) {
      const int ix = static_cast<int>(std::floor((x - pl.sq_x0) / pl.square));
      const int iy = static_cast<int>(std::floor((y - pl.sq_y0) / pl.square));
      hit->sub = static_cast<uint8_t>(1 + ((ix + iy) & 1));  // 1 = black, 2 = white
    } else {
      hit->sub = 3;  // white margin
    }
  } else {
    hit->part = Part::kBackdrop;
    hit->sub = 0;
  }
  return true;
}

bool IntersectGround(const Vec3& o, const Vec3& d, float t_min, Hit* hit) {
  if (d.z >= -1e-7f || o.z <= 0.f) return false;
  const float t = -o.z / d.z;
  if (t <= t_min || t >= hit->t) return false;
  hit->t = t;
  hit->part = Part::kGround;
  hit->sub = 0;
  hit->s0 = o.x + d.x * t;
  hit->s1 = o.y + d.y * t;
  hit->s2 = 0.f;
  hit->normal = Vec3(0.f, 0.f, 1.f);
  return true;
}

void AddPrim(CompiledScene* scene, PrimKind kind, int index, const Vec3& centre, float radius,
             const Rgb& color, bool casts, bool footprint) {
  Prim p;
  p.kind = kind;
  p.index = index;
  p.bound_centre = centre;
  p.bound_radius = radius;
  p.color = color;
  p.casts_shadow = casts;
  p.shadow_footprint = footprint;
  scene->prims.push_back(p);
}

}  // namespace

CompiledScene CompileScene(const World& world) {
  CompiledScene scene;
  scene.world = &world;
  for (size_t i = 0; i < world.flowers.size(); ++i) {
    const FlowerPrim fp = CompileFlower(world.flowers[i], static_cast<int>(i));
    float z_lo = 0.f, z_hi = 0.f;
    for (int l = 0; l < fp.layers; ++l) {
      z_hi = std::max(z_hi, fp.layer_curvature[l] * fp.layer_length[l] * fp.layer_length[l]);
    }
    z_lo = std::min(z_lo, fp.centre_height - fp.centre_rz);
    z_hi = std::max(z_hi, fp.centre_height + fp.centre_rz);
    const float half = 0.5f * (z_hi - z_lo);
    const float radius = std::max(fp.radius, fp.centre_rx);
    const Vec3 centre = fp.base + fp.w * (0.5f * (z_lo + z_hi));
    scene.flowers.push_back(fp);
    AddPrim(&scene, PrimKind::kFlower, static_cast<int>(i), centre,
            std::sqrt(radius * radius + half * half) * 1.01f + 0.05f, world.flowers[i].petal_color,
            true, true);
  }
  for (size_t i = 0; i < world.leaves.size(); ++i) {
    const Leaf& leaf = world.leaves[i];
    LeafPrim lp;
    lp.normal = Normalized(Vec3(leaf.normal_in_world));
    const Vec3 tip(leaf.tip_direction_in_world);
    lp.tip = Normalized(tip - lp.normal * Dot(tip, lp.normal));
    lp.side = Cross(lp.normal, lp.tip);
    lp.base = Vec3(leaf.base_in_world);
    lp.length = static_cast<float>(leaf.length_mm);
    lp.half_width = static_cast<float>(0.5 * leaf.width_mm);
    lp.lobes = leaf.lobes;
    lp.lobe_depth = static_cast<float>(leaf.lobe_depth);
    lp.palmate = leaf.shape == LeafShape::kPalmate;
    lp.seed = static_cast<uint32_t>(SplitMix64(leaf.texture_seed));
    lp.occlusion = 0.72f + 0.28f * HashUnit(static_cast<int>(i), 1, lp.seed);
    scene.leaves.push_back(lp);
    const float half_len = 0.55f * lp.length;
    AddPrim(&scene, PrimKind::kLeaf, static_cast<int>(i), lp.base + lp.tip * (0.45f * lp.length),
            std::sqrt(half_len * half_len + lp.half_width * lp.half_width) * 1.02f, leaf.color,
            true, true);
  }
  for (size_t i = 0; i < world.stems.size(); ++i) {
    const Stem& stem = world.stems[i];
    const Vec3 a(stem.start_in_world), b(stem.end_in_world);
    const float length = std::sqrt(Dot(b - a, b - a));
    const auto radius = static_cast<float>(stem.radius_mm);
    const float piece = std::max(40.f, 6.f * radius);
    const int pieces = std::clamp(static_cast<int>(std::ceil(length / piece)), 1, 1000);
    for (int k = 0; k < pieces; ++k) {
      StemPrim sp;
      sp.a = Lerp(a, b, static_cast<float>(k) / static_cast<float>(pieces));
      sp.b = Lerp(a, b, static_cast<float>(k + 1) / static_cast<float>(pieces));
      sp.radius = radius;
      sp.start_along = length * static_cast<float>(k) / static_cast<float>(pieces);
      sp.stem_index = static_cast<int>(i);
      sp.structure = stem.kind == StemKind::kStructure;
      const int index = static_cast<int>(scene.stems.size());
      scene.stems.push_back(sp);
      const Vec3 half = (sp.b - sp.a) * 0.5f;
      // Stems cast shadows but do not widen the shadow map (tall vines would blur it).
      AddPrim(&scene, PrimKind::kStem, index, sp.a + half,
              std::sqrt(Dot(half, half)) + sp.radius * 1.01f + 0.05f, stem.color, true, false);
    }
  }
  if (world.chessboard) {
    const ChessboardTarget& board = *world.chessboard;
    const Eigen::Matrix3d r = board.world_from_board.RotationMatrix();
    PlanePrim pl;
    pl.origin = Vec3(board.world_from_board.translation);
    pl.ax = Vec3(Eigen::Vector3d(r.col(0)));
    pl.ay = Vec3(Eigen::Vector3d(r.col(1)));
    pl.normal = Vec3(Eigen::Vector3d(r.col(2)));
    const auto s = static_cast<float>(board.square_mm);
    const auto m = static_cast<float>(board.margin_mm);
    pl.square = s;
    pl.sq_x0 = -s;
    pl.sq_y0 = -s;
    pl.sq_x1 = static_cast<float>(board.inner_cols) * s;
    pl.sq_y1 = static_cast<float>(board.inner_rows) * s;
    pl.x0 = pl.sq_x0 - m;
    pl.y0 = pl.sq_y0 - m;
    pl.x1 = pl.sq_x1 + m;
    pl.y1 = pl.sq_y1 + m;
    const int index = static_cast<int>(scene.planes.size());
    scene.planes.push_back(pl);
    const Vec3 centre = pl.origin + pl.ax * (0.5f * (pl.x0 + pl.x1)) + pl.ay * (0.5f * (pl.y0 + pl.y1));
    const float hx = 0.5f * (pl.x1 - pl.x0), hy = 0.5f * (pl.y1 - pl.y0);
    AddPrim(&scene, PrimKind::kBoard, index, centre, std::sqrt(hx * hx + hy * hy) * 1.01f + 0.1f,
            Rgb{0.8f, 0.8f, 0.8f}, true, true);
  }
  if (world.backdrop) {
    const Backdrop& bd = *world.backdrop;
    PlanePrim pl;
    pl.normal = Normalized(Vec3(bd.normal_in_world));
    pl.ay = Normalized(Vec3(bd.up_in_world));
    pl.ax = Normalized(Cross(pl.ay, pl.normal));
    pl.origin = Vec3(bd.centre_in_world);
    pl.x0 = -static_cast<float>(bd.half_width_mm);
    pl.x1 = static_cast<float>(bd.half_width_mm);
    pl.y0 = -static_cast<float>(bd.half_height_mm);
    pl.y1 = static_cast<float>(bd.half_height_mm);
    const int index = static_cast<int>(scene.planes.size());
    scene.planes.push_back(pl);
    AddPrim(&scene, PrimKind::kBackdrop, index, pl.origin,
            std::sqrt(pl.x1 * pl.x1 + pl.y1 * pl.y1) * 1.01f, bd.color, false, false);
  }
  scene.ground_prim = static_cast<int>(scene.prims.size());
  AddPrim(&scene, PrimKind::kGround, 0, Vec3(), -1.f, world.ground.color, false, false);
  return scene;
}

namespace {

// The per-ray hot path: inlined into the tracing loops below.
[[gnu::always_inline]] inline bool IntersectPrimImpl(const CompiledScene& scene, int prim_index,
                                                     const Vec3& origin, const Vec3& dir,
                                                     float t_min, Hit* hit) {
  const Prim& prim = scene.prims[static_cast<size_t>(prim_index)];
  bool ok = false;
  switch (prim.kind) {
    case PrimKind::kFlower:
      ok = IntersectFlower(scene.flowers[static_cast<size_t>(prim.index)], prim, origin, dir, t_min,
                           hit);
      break;
    case PrimKind::kLeaf:
      ok = IntersectLeaf(scene.leaves[static_cast<size_t>(prim.index)], origin, dir, t_min, hit);
      break;
    case PrimKind::kStem:
      ok = IntersectStem(scene.stems[static_cast<size_t>(prim.index)], origin, dir, t_min, hit);
      break;
    case PrimKind::kBoard:
    case PrimKind::kBackdrop:
      ok = IntersectPlane(scene.planes[static_cast<size_t>(prim.index)], prim.kind, origin, dir,
                          t_min, hit);
      break;
    case PrimKind::kGround:
      ok = IntersectGround(origin, dir, t_min, hit);
      break;
  }
  if (ok) hit->prim = prim_index;
  return ok;
}

void Include(float v, float* lo, float* hi) {
  *lo = std::min(*lo, v);
  *hi = std::max(*hi, v);
}

// Normalised-plane interval [lo, hi] covered by a sphere (centre (c, cz), radius r) seen from the
// origin, for one image axis. Exact for a sphere in front of the camera (cz > r).
void SphereInterval(float c, float cz, float r, float* lo, float* hi) {
  const float d = std::sqrt(c * c + cz * cz);
  const float beta = std::asin(std::min(1.f, r / d));
  const float alpha = std::atan2(c, cz);
  Include(std::tan(alpha - beta), lo, hi);
  Include(std::tan(alpha + beta), lo, hi);
}

// Adds the projection of a sphere; false when it reaches behind the image plane.
bool AddSphere(const Frame3& camera_from_world, const Vec3& centre, float radius, ImageBounds* b) {
  const Vec3 c = camera_from_world.Apply(centre);
  if (c.z - radius <= 1e-3f) return false;
  SphereInterval(c.x, c.z, radius, &b->x_lo, &b->x_hi);
  SphereInterval(c.y, c.z, radius, &b->y_lo, &b->y_hi);
  return true;
}

// Adds the projection of a point; false when it is behind the image plane.
bool AddPoint(const Frame3& camera_from_world, const Vec3& p, ImageBounds* b) {
  const Vec3 c = camera_from_world.Apply(p);
  if (c.z <= 1e-3f) return false;
  Include(c.x / c.z, &b->x_lo, &b->x_hi);
  Include(c.y / c.z, &b->y_lo, &b->y_hi);
  return true;
}

}  // namespace

bool IntersectPrim(const CompiledScene& scene, int prim_index, const Vec3& origin, const Vec3& dir,
                   float t_min, Hit* hit) {
  return IntersectPrimImpl(scene, prim_index, origin, dir, t_min, hit);
}

ImageBounds PrimImageBounds(const CompiledScene& scene, int prim_index,
                            const Frame3& camera_from_world) {
  const Prim& prim = scene.prims[static_cast<size_t>(prim_index)];
  ImageBounds b;
  const Vec3 c = camera_from_world.Apply(prim.bound_centre);
  b.near = std::sqrt(Dot(c, c)) - prim.bound_radius;
  if (prim.bound_radius < 0.f) {
    b.everywhere = true;
    b.near = -1.f;
    return b;
  }
  if (c.z + prim.bound_radius <= 0.f) {
    b.nowhere = true;  // wholly behind the camera: no camera ray can reach it
    return b;
  }
  bool ok = true;
  switch (prim.kind) {
    case PrimKind::kLeaf: {
      // The blade lies inside its plane rectangle: the projected rectangle bounds it (a convex
      // quad projects to the hull of its projected corners).
      const LeafPrim& l = scene.leaves[static_cast<size_t>(prim.index)];
      const float a0 = l.palmate ? -0.1f * l.length : 0.f;
      for (const float a : {a0, l.length}) {
        for (const float side : {-l.half_width, l.half_width}) {
          ok = ok && AddPoint(camera_from_world, l.base + l.tip * a + l.side * side, &b);
        }
      }
      break;
    }
    case PrimKind::kStem: {
      const StemPrim& st = scene.stems[static_cast<size_t>(prim.index)];
      ok = AddSphere(camera_from_world, st.a, st.radius * 1.01f, &b) &&
           AddSphere(camera_from_world, st.b, st.radius * 1.01f, &b);
      break;
    }
    case PrimKind::kBoard:
    case PrimKind::kBackdrop: {
      const PlanePrim& pl = scene.planes[static_cast<size_t>(prim.index)];
      for (const float x : {pl.x0, pl.x1}) {
        for (const float y : {pl.y0, pl.y1}) {
          ok = ok && AddPoint(camera_from_world, pl.origin + pl.ax * x + pl.ay * y, &b);
        }
      }
      break;
    }
    case PrimKind::kFlower:
    case PrimKind::kGround:
      ok = AddSphere(camera_from_world, prim.bound_centre, prim.bound_radius, &b);
      break;
  }
  if (!ok) {
    b = ImageBounds{};
    b.everywhere = true;
    b.near = std::sqrt(Dot(c, c)) - prim.bound_radius;
    return b;
  }
  // Float rounding margin.
  const float eps = 1e-5f * (1.f + std::max(std::abs(b.x_lo), std::abs(b.x_hi)));
  b.x_lo -= eps;
  b.x_hi += eps;
  b.y_lo -= eps;
  b.y_hi += eps;
  return b;
}

void TraceCandidates(const CompiledScene& scene, const Candidate* flowers, int n_flowers,
                     const Candidate* others, int n_others, const Vec3& origin, const Vec3& dir,
                     float t_min, bool count_flowers, Hit* hit, int* flowers_hit,
                     int* n_flowers_hit) {
  const float kMin = t_min;
  *n_flowers_hit = 0;
  if (count_flowers) {
    for (int i = 0; i < n_flowers; ++i) {
      Hit fh;
      if (IntersectPrimImpl(scene, flowers[i].prim, origin, dir, kMin, &fh)) {
        flowers_hit[(*n_flowers_hit)++] = scene.prims[static_cast<size_t>(flowers[i].prim)].index;
        if (fh.t < hit->t) *hit = fh;
      }
    }
  }
  for (int i = 0; i < n_others; ++i) {
    if (others[i].near >= hit->t) break;
    IntersectPrimImpl(scene, others[i].prim, origin, dir, kMin, hit);
  }
  if (!count_flowers) {
    for (int i = 0; i < n_flowers; ++i) {
      if (flowers[i].near >= hit->t) break;
      IntersectPrimImpl(scene, flowers[i].prim, origin, dir, kMin, hit);
    }
  }
}

Hit TraceAll(const CompiledScene& scene, const Vec3& origin, const Vec3& dir, float t_min) {
  Hit hit;
  for (int i = 0; i < static_cast<int>(scene.prims.size()); ++i) {
    IntersectPrim(scene, i, origin, dir, t_min, &hit);
  }
  return hit;
}

}  // namespace anthesis::robot::sim::internal
