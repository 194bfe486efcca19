// The world compiled for ray casting: every object becomes a primitive in float with its local
// frame precomputed, a bounding sphere, and a ray intersection routine. Rays use unit
// directions; t is the distance along the ray in mm.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "robot/sim/internal/sim_math.h"
#include "robot/sim/renderer.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim::internal {

enum class PrimKind : uint8_t { kFlower, kLeaf, kStem, kBoard, kBackdrop, kGround };

inline constexpr int kMaxPetalLayers = 3;

struct FlowerPrim {
  Vec3 base, u, v, w;  // local frame: origin at the cup bottom, w = growth axis
  float radius = 0.f;  // petal-ring radius R
  int layers = 1;
  int petals = 5;
  float phase = 0.f;
  float half_width = 0.f;  // petal half-width in mm
  float fused_radius = 0.f;  // petals are joined below this radius (cantaloupe corolla)
  float inner_radius = 0.f;  // petals start here (chrysanthemum: under the disc)
  float layer_curvature[kMaxPetalLayers] = {};  // cup h = c * r^2 per layer
  float layer_length[kMaxPetalLayers] = {};     // petal length per layer, mm
  float layer_phase[kMaxPetalLayers] = {};
  float centre_height = 0.f;  // ellipsoid centre along w
  float centre_rx = 0.f;      // ellipsoid radius across w
  float centre_rz = 0.f;      // along w
  bool chrysanthemum = false;
  uint32_t seed = 0;
  int flower_index = 0;  // index into World::flowers
  // Per petal (layer * petals + k): length from the centre and half-width, mm (jittered).
  std::vector<float> petal_length;
  std::vector<float> petal_half_width;
};

struct LeafPrim {
  Vec3 base, tip, side, normal;  // tip, side, normal: orthonormal
  float length = 0.f, half_width = 0.f;
  int lobes = 5;
  float lobe_depth = 0.f;
  bool palmate = true;
  uint32_t seed = 0;
  float occlusion = 1.f;  // ambient light reaching it (leaves deep in the canopy get less)
};

// One piece of a stem (long stems are cut into short pieces so their bounding spheres stay tight).
struct StemPrim {
  Vec3 a, b;  // segment ends
  float radius = 0.f;
  float start_along = 0.f;  // distance of `a` from the stem's start, mm (for texturing)
  int stem_index = 0;       // into World::stems
  bool structure = false;
};

// Rectangle in a plane: board or backdrop.
struct PlanePrim {
  Vec3 origin, ax, ay, normal;  // in-plane unit axes, unit normal
  float x0 = 0.f, x1 = 0.f, y0 = 0.f, y1 = 0.f;  // extent in (ax, ay) coordinates, mm
  // Board only: printed squares span [sq_x0, sq_x1] x [sq_y0, sq_y1], square side `square`.
  float square = 0.f, sq_x0 = 0.f, sq_x1 = 0.f, sq_y0 = 0.f, sq_y1 = 0.f;
};

struct Prim {
  PrimKind kind = PrimKind::kLeaf;
  int index = 0;  // into the kind's array
  Vec3 bound_centre;
  float bound_radius = 0.f;  // < 0: unbounded (ground)
  bool casts_shadow = true;
  bool shadow_footprint = true;  // counts for the shadow map's extent
  Rgb color;
};

struct Hit {
  float t = std::numeric_limits<float>::infinity();
  int prim = -1;
  Part part = Part::kNothing;
  uint8_t sub = 0;    // petal index, square colour...: changes of it mark edges
  float s0 = 0.f;     // surface coordinates for texturing (meaning per kind)
  float s1 = 0.f;
  float s2 = 0.f;
  Vec3 normal;        // unit geometric normal (not yet facing the ray)
};

struct CompiledScene {
  std::vector<Prim> prims;
  std::vector<FlowerPrim> flowers;
  std::vector<LeafPrim> leaves;
  std::vector<StemPrim> stems;
  std::vector<PlanePrim> planes;
  const World* world = nullptr;
  int ground_prim = -1;
};

CompiledScene CompileScene(const World& world);

// Nearest hit of one primitive with t in (t_min, hit->t); updates *hit and returns true if closer.
bool IntersectPrim(const CompiledScene& scene, int prim_index, const Vec3& origin, const Vec3& dir,
                   float t_min, Hit* hit);

// A primitive to test for a ray bundle (a tile), with a lower bound of its distance.
struct Candidate {
  int prim;
  float near;
};

// Nearest hit of a ray among candidate lists sorted by `near`. With `count_flowers`, every flower
// is tested in full and each flower the ray meets (at any depth) is appended to flowers_hit
// (room for n_flowers entries); otherwise flowers are pruned by distance like the rest.
void TraceCandidates(const CompiledScene& scene, const Candidate* flowers, int n_flowers,
                     const Candidate* others, int n_others, const Vec3& origin, const Vec3& dir,
                     float t_min, bool count_flowers, Hit* hit, int* flowers_hit,
                     int* n_flowers_hit);

// Where a primitive can appear in a camera: bounds of its projection in normalised image
// coordinates (x/z, y/z), and a lower bound of its distance from the camera centre.
struct ImageBounds {
  float x_lo = 1e30f, x_hi = -1e30f, y_lo = 1e30f, y_hi = -1e30f;
  float near = 0.f;
  bool everywhere = false;  // unbounded, or reaching behind the camera: test it in every tile
  bool nowhere = false;     // wholly behind the camera
};
ImageBounds PrimImageBounds(const CompiledScene& scene, int prim_index, const Frame3& camera_from_world);

// Nearest hit over all primitives (no acceleration: for a handful of rays).
Hit TraceAll(const CompiledScene& scene, const Vec3& origin, const Vec3& dir, float t_min = 1e-3f);

}  // namespace anthesis::robot::sim::internal
