#include "robot/sim/scene_generator.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "robot/sim/internal/scene_conditions.h"
#include "robot/sim/internal/scene_geometry.h"
#include "robot/sim/internal/sim_math.h"

namespace anthesis::robot::sim {

using internal::HsvToLinear;
using internal::SceneRng;
using internal::TiltedDirection;

namespace {

constexpr double kDeg = M_PI / 180.0;

Error Invalid(const std::string& what) {
  return MakeError(ErrorCode::kInvalidArgument, "scene options: " + what);
}

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// The scene builder: keeps the framing camera and what is placed so far.
class Builder {
 public:
  Builder(const SceneOptions& options, uint64_t seed)
      : o_(options), rng_(seed), camera_(options.camera) {
    camera_from_world_ = options.framing_camera_from_world.value_or(DefaultFramingPose(options.species));
    world_from_camera_ = camera_from_world_.Inverse();
    eye_ = world_from_camera_.translation;
    const Eigen::Vector3d view = world_from_camera_.rotation * Eigen::Vector3d::UnitZ();
    Eigen::Vector3d horizontal(view.x(), view.y(), 0.0);
    if (horizontal.norm() < 0.2) {
      // Looking (nearly) straight down or up: use the image's up direction instead.
      const Eigen::Vector3d image_up = world_from_camera_.rotation * -Eigen::Vector3d::UnitY();
      horizontal = Eigen::Vector3d(image_up.x(), image_up.y(), 0.0);
    }
    if (horizontal.norm() < 1e-6) horizontal = Eigen::Vector3d::UnitY();
    view_horizontal_ = horizontal.normalized();
    world_.species = options.species;
    world_.seed = seed;
    world_.framing_camera_from_world = camera_from_world_;
  }

  World Build() {
    world_.lighting = internal::DrawLighting(o_.light, view_horizontal_, rng_);
    internal::ImagingDraw draw;
    draw.sensor_noise = o_.sensor_noise;
    draw.blur = o_.blur;
    draw.max_defocus_px = o_.max_defocus_px;
    draw.max_motion_blur_px = o_.max_motion_blur_px;
    draw.focus_min_mm = o_.depth_min_mm;
    draw.focus_max_mm = o_.depth_max_mm;
    world_.imaging = internal::DrawImaging(world_.lighting.preset, draw, rng_);
    PlaceGroundAndBackdrop();
    PlaceFlowers();
    PlaceVines();
    PlaceFlowerStems();
    PlaceLeaves();
    PlaceOccluders();
    if (world_.lighting.preset == LightPreset::kDappled) PlaceGreenhouseFrame();
    return std::move(world_);
  }

 private:
  bool Chrysanthemum() const { return o_.species == vision::Species::kChrysanthemum; }

  Eigen::Vector3d ToWorld(const Eigen::Vector3d& point_in_camera) const {
    return world_from_camera_ * point_in_camera;
  }
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& point_in_world) const {
    return camera_from_world_ * point_in_world;
  }
  Eigen::Vector3d TowardsCamera(const Eigen::Vector3d& p) const { return (eye_ - p).normalized(); }

  void PlaceGroundAndBackdrop() {
    Ground& g = world_.ground;
    g.texture_seed = rng_.Next();
    if (!Chrysanthemum() && rng_.Chance(0.5)) {
      g.kind = GroundKind::kMulch;
      g.color = {0.03f, 0.03f, 0.033f};
    } else {
      g.kind = GroundKind::kSoil;
      const double s = rng_.Uniform(0.7, 1.3);
      g.color = {static_cast<float>(0.1 * s), static_cast<float>(0.065 * s),
                 static_cast<float>(0.038 * s)};
    }
    if (Chrysanthemum()) return;  // the camera looks down at the bed: the ground is the backdrop
    Backdrop b;
    b.texture_seed = rng_.Next();
    b.kind = rng_.Chance(0.7) ? BackdropKind::kFoliage : BackdropKind::kGreenhouse;
    const double distance = o_.depth_max_mm + rng_.Uniform(400.0, 1200.0);
    b.centre_in_world = eye_ + view_horizontal_ * distance;
    b.centre_in_world.z() = std::max(b.centre_in_world.z(), 1000.0);
    b.normal_in_world = -view_horizontal_;
    b.up_in_world = Eigen::Vector3d::UnitZ();
    b.half_width_mm = 5000.0;
    b.half_height_mm = b.centre_in_world.z() + 500.0;  // reaches down to the ground
    if (b.kind == BackdropKind::kFoliage) {
      b.color = HsvToLinear(rng_.Uniform(80, 110), rng_.Uniform(0.5, 0.8), rng_.Uniform(0.3, 0.45));
    } else {
      b.color = HsvToLinear(rng_.Uniform(60, 120), rng_.Uniform(0.02, 0.1), rng_.Uniform(0.7, 0.85));
    }
    b.brightness = world_.lighting.preset == LightPreset::kBacklight ? rng_.Uniform(1.8, 3.0)
                                                                      : rng_.Uniform(0.8, 1.3);
    world_.backdrop = b;
  }

  Flower DrawFlowerShape(double radius) {
    Flower f;
    f.species = o_.species;
    f.petal_radius_mm = radius;
    f.petal_phase_rad = rng_.Uniform(0.0, 2.0 * M_PI);
    f.texture_seed = rng_.Next();
    if (!Chrysanthemum()) {
      f.ring_offset_mm = radius * rng_.Uniform(0.22, 0.4);
      f.pistil_height_mm = radius * rng_.Uniform(0.08, 0.14);
      f.centre_radius_mm = radius * rng_.Uniform(0.16, 0.24);
      f.centre_half_height_mm = f.centre_radius_mm;
      f.petal_layers = 1;
      f.petals_per_layer = 5;
      f.petal_width_ratio = rng_.Uniform(0.5, 0.62);
      f.petal_notch = rng_.Uniform(0.25, 0.4);
      const bool pale = rng_.Chance(0.3);
      f.petal_color = HsvToLinear(rng_.Uniform(46, 58), pale ? rng_.Uniform(0.45, 0.62) : rng_.Uniform(0.7, 0.95),
                                  rng_.Uniform(0.8, 0.97));
      f.centre_color = HsvToLinear(rng_.Uniform(38, 62), rng_.Uniform(0.65, 0.9), rng_.Uniform(0.38, 0.55));
    } else {
      f.ring_offset_mm = radius * rng_.Uniform(0.12, 0.25);
      f.centre_radius_mm = radius * rng_.Uniform(0.22, 0.32);
      f.centre_half_height_mm = f.centre_radius_mm * rng_.Uniform(0.35, 0.55);
      f.pistil_height_mm = f.centre_half_height_mm * 1.3;
      f.petal_layers = rng_.Int(2, 3);
      f.petals_per_layer = rng_.Int(18, 30);
      f.petal_width_ratio = rng_.Uniform(1.2, 1.8) / radius;
      f.petal_notch = 0.0;
      f.petal_color = HsvToLinear(rng_.Uniform(40, 60), rng_.Uniform(0.02, 0.12), rng_.Uniform(0.86, 0.97));
      f.centre_color = HsvToLinear(rng_.Uniform(40, 50), rng_.Uniform(0.8, 0.98), rng_.Uniform(0.72, 0.9));
    }
    return f;
  }

  void PlaceFlowers() {
    const int count = rng_.Int(o_.min_flowers, o_.max_flowers);
    // Pixel centres run from 0 to size - 1: keep the pistils `m` inside that range.
    const double w = camera_.width - 1.0, h = camera_.height - 1.0, m = o_.image_margin_px;
    for (int i = 0; i < count; ++i) {
      for (int attempt = 0; attempt < 80; ++attempt) {
        const double radius = rng_.Uniform(o_.petal_radius_min_mm, o_.petal_radius_max_mm);
        Eigen::Vector2d px(rng_.Uniform(m, w - m), rng_.Uniform(m, h - m));
        double depth = rng_.Uniform(o_.depth_min_mm, o_.depth_max_mm);
        const bool overlap = !world_.flowers.empty() && rng_.Chance(o_.overlap_share);
        if (overlap) {
          // Next to an existing flower, so the two overlap in the image.
          const Flower& other = world_.flowers[static_cast<size_t>(rng_.Int(0, static_cast<int>(world_.flowers.size()) - 1))];
          const Eigen::Vector3d oc = ToCamera(other.pistil_in_world);
          const Eigen::Vector2d opx = camera_.Project(oc);
          depth = std::clamp(oc.z() + rng_.Uniform(-60.0, 60.0), o_.depth_min_mm, o_.depth_max_mm);
          const double r_px = camera_.fx * (radius / depth + other.petal_radius_mm / oc.z());
          const double a = rng_.Uniform(0.0, 2.0 * M_PI);
          px = opx + rng_.Uniform(0.6, 1.0) * r_px * Eigen::Vector2d(std::cos(a), std::sin(a));
          if (px.x() < m || px.y() < m || px.x() > w - m || px.y() > h - m) continue;
        }
        Flower f = DrawFlowerShape(radius);
        f.pistil_in_world = ToWorld(camera_.BackProject(px, depth));
        const double tilt = rng_.Uniform(o_.tilt_min_deg, o_.tilt_max_deg) * kDeg;
        f.axis_in_world = TiltedDirection(TowardsCamera(f.pistil_in_world), tilt,
                                          rng_.Uniform(0.0, 2.0 * M_PI));
        if (Collides(f)) continue;
        f.id = static_cast<int>(world_.flowers.size()) + 1;
        world_.flowers.push_back(f);
        break;
      }
    }
  }

  bool Collides(const Flower& f) const {
    for (const Flower& g : world_.flowers) {
      const double d = (f.RingCentreInWorld() - g.RingCentreInWorld()).norm();
      if (d < 1.08 * (f.petal_radius_mm + g.petal_radius_mm)) return true;
    }
    return false;
  }

  // Vertical main stems (trellised vines, or chrysanthemum stalks) near the flowers.
  void PlaceVines() {
    const Rgb stem_color = HsvToLinear(rng_.Uniform(75, 100), rng_.Uniform(0.45, 0.7), rng_.Uniform(0.3, 0.45));
    stem_color_ = stem_color;
    // One stem per flower, behind it (vine i belongs to flower i), then a few more.
    for (const Flower& f : world_.flowers) {
      const Eigen::Vector3d behind = f.BaseInWorld() + view_horizontal_ * rng_.Uniform(25.0, 60.0) +
                                     Eigen::Vector3d(rng_.Uniform(-30, 30), rng_.Uniform(-30, 30), 0.0);
      AddVine(behind, false);
    }
    const int extra = rng_.Int(1, 3);
    for (int i = 0; i < extra; ++i) {
      const Eigen::Vector2d px(rng_.Uniform(0, camera_.width), rng_.Uniform(0, camera_.height));
      const Eigen::Vector3d p =
          ToWorld(camera_.BackProject(px, rng_.Uniform(o_.depth_min_mm, o_.depth_max_mm) + 40.0));
      AddVine(p, true);
    }
  }

  void AddVine(const Eigen::Vector3d& near, bool skip_if_crowded) {
    if (skip_if_crowded) {
      for (const Eigen::Vector3d& v : vines_) {
        if (std::hypot(v.x() - near.x(), v.y() - near.y()) < 70.0) return;
      }
    }
    vines_.push_back(near);
    Stem s;
    s.start_in_world = Eigen::Vector3d(near.x(), near.y(), 0.0);
    const double top = Chrysanthemum() ? std::max(near.z() - 20.0, 10.0) : eye_.z() + 900.0;
    s.end_in_world = Eigen::Vector3d(near.x() + rng_.Uniform(-30, 30), near.y() + rng_.Uniform(-30, 30), top);
    s.radius_mm = Chrysanthemum() ? rng_.Uniform(2.5, 4.0) : rng_.Uniform(3.5, 6.0);
    s.color = stem_color_;
    world_.stems.push_back(s);
  }

  // The nearest point on any vine to `p` (vines are near-vertical segments).
  Eigen::Vector3d NearestVinePoint(const Eigen::Vector3d& p, double* distance) const {
    Eigen::Vector3d best = p;
    *distance = 1e30;
    for (size_t i = 0; i < vines_.size(); ++i) {
      const Stem& s = world_.stems[i];
      const Eigen::Vector3d ab = s.end_in_world - s.start_in_world;
      const double t = std::clamp((p - s.start_in_world).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      const Eigen::Vector3d q = s.start_in_world + t * ab;
      const double d = (q - p).norm();
      if (d < *distance) {
        *distance = d;
        best = q;
      }
    }
    return best;
  }

  // The point of vine `index` at the height of `p`, or its top.
  Eigen::Vector3d VinePointAt(size_t index, double z) const {
    const Stem& s = world_.stems[index];
    const Eigen::Vector3d ab = s.end_in_world - s.start_in_world;
    const double t = std::clamp((z - s.start_in_world.z()) / ab.z(), 0.0, 1.0);
    return s.start_in_world + t * ab;
  }

  void PlaceFlowerStems() {
    for (size_t i = 0; i < world_.flowers.size(); ++i) {
      const Flower& f = world_.flowers[i];
      const Eigen::Vector3d base = f.BaseInWorld();
      const Eigen::Vector3d axis = f.axis_in_world;
      Stem neck;
      neck.color = stem_color_;
      if (!Chrysanthemum()) {
        // Female cantaloupe flowers sit on a small fuzzy ovary behind the corolla.
        Stem ovary;
        ovary.radius_mm = rng_.Uniform(3.5, 5.0);
        // Its round front end must stay behind the cup floor.
        ovary.start_in_world = base - axis * (ovary.radius_mm + 0.8);
        ovary.end_in_world = ovary.start_in_world - axis * rng_.Uniform(6.0, 10.0);
        ovary.color = HsvToLinear(rng_.Uniform(70, 95), rng_.Uniform(0.4, 0.6), rng_.Uniform(0.45, 0.6));
        world_.stems.push_back(ovary);
        neck.start_in_world = ovary.end_in_world;
        neck.radius_mm = rng_.Uniform(1.5, 2.3);
      } else {
        // Chrysanthemum heads sit on upright stalks: the neck bends from the axis to straight down.
        neck.radius_mm = rng_.Uniform(1.2, 2.0);
        neck.start_in_world = base - axis * (neck.radius_mm + 0.5);
        neck.end_in_world = neck.start_in_world - axis * 12.0;
        world_.stems.push_back(neck);
        Stem stalk = neck;
        stalk.start_in_world = neck.end_in_world;
        stalk.end_in_world = stalk.start_in_world +
                             Eigen::Vector3d(rng_.Uniform(-25, 25), rng_.Uniform(-25, 25),
                                             -std::min(stalk.start_in_world.z(), rng_.Uniform(120, 250)));
        world_.stems.push_back(stalk);
        continue;
      }
      // The pedicel runs back and down to the flower's own vine.
      neck.end_in_world = VinePointAt(i, neck.start_in_world.z() - rng_.Uniform(20.0, 60.0));
      world_.stems.push_back(neck);
    }
  }

  Leaf DrawLeaf() {
    Leaf l;
    l.texture_seed = rng_.Next();
    if (!Chrysanthemum()) {
      l.shape = LeafShape::kPalmate;
      l.length_mm = rng_.Uniform(70.0, 140.0);
      l.width_mm = l.length_mm * rng_.Uniform(0.9, 1.15);
      l.lobes = rng_.Int(3, 5);
      l.lobe_depth = rng_.Uniform(0.08, 0.25);
      l.color = HsvToLinear(rng_.Uniform(75, 112), rng_.Uniform(0.45, 0.85), rng_.Uniform(0.25, 0.55));
    } else {
      l.shape = LeafShape::kLobed;
      l.length_mm = rng_.Uniform(40.0, 75.0);
      l.width_mm = l.length_mm * rng_.Uniform(0.5, 0.7);
      l.lobes = rng_.Int(2, 3);
      l.lobe_depth = rng_.Uniform(0.3, 0.55);
      l.color = HsvToLinear(rng_.Uniform(85, 125), rng_.Uniform(0.45, 0.8), rng_.Uniform(0.2, 0.45));
    }
    return l;
  }

  // Puts `leaf` with its blade centre at `centre`, facing roughly towards the camera.
  void OrientLeaf(Leaf* leaf, const Eigen::Vector3d& centre, double max_tilt_deg) {
    leaf->normal_in_world = TiltedDirection(TowardsCamera(centre), rng_.Uniform(0.0, max_tilt_deg) * kDeg,
                                            rng_.Uniform(0.0, 2.0 * M_PI));
    Eigen::Vector3d tip = internal::Perpendicular(leaf->normal_in_world);
    tip = Eigen::AngleAxisd(rng_.Uniform(0.0, 2.0 * M_PI), leaf->normal_in_world) * tip;
    if (!Chrysanthemum()) {
      // Large leaves hang: bias the tip downwards.
      Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
      down -= leaf->normal_in_world * down.dot(leaf->normal_in_world);
      if (down.norm() > 0.2) tip = (tip + 1.2 * down.normalized()).normalized();
    }
    tip -= leaf->normal_in_world * tip.dot(leaf->normal_in_world);
    leaf->tip_direction_in_world = tip.normalized();
    leaf->base_in_world = centre - leaf->tip_direction_in_world * (0.45 * leaf->length_mm);
  }

  Eigen::Vector3d LeafCentre(const Leaf& l) const {
    return l.base_in_world + l.tip_direction_in_world * (0.45 * l.length_mm);
  }
  double LeafRadius(const Leaf& l) const { return 0.6 * std::max(l.length_mm, l.width_mm); }

  // Does the blade's plane pass through flower `f` (closer than its radius, within the blade)?
  bool CutsFlower(const Leaf& l, const Flower& f) const {
    const Eigen::Vector3d c = 0.5 * (f.BaseInWorld() + f.RingCentreInWorld());
    const Eigen::Vector3d rel = c - LeafCentre(l);
    const double plane_distance = std::abs(rel.dot(l.normal_in_world));
    const double in_plane = (rel - rel.dot(l.normal_in_world) * l.normal_in_world).norm();
    return plane_distance < f.petal_radius_mm + 4.0 && in_plane < LeafRadius(l) + f.petal_radius_mm;
  }

  // Does the leaf overlap flower `f` in the framing image while not being well behind it?
  bool InFrontOf(const Leaf& l, const Flower& f) const {
    const Eigen::Vector3d lc = ToCamera(LeafCentre(l)), fc = ToCamera(f.pistil_in_world);
    if (lc.z() <= 1.0 || fc.z() <= 1.0) return false;
    const Eigen::Vector2d lp(lc.x() / lc.z(), lc.y() / lc.z()), fp(fc.x() / fc.z(), fc.y() / fc.z());
    const double reach = LeafRadius(l) / lc.z() + f.petal_radius_mm / fc.z();
    return (lp - fp).norm() < reach && lc.z() < fc.z() + f.petal_radius_mm + 30.0;
  }

  void AddPetiole(const Leaf& l) {
    Stem p;
    p.color = stem_color_;
    p.radius_mm = Chrysanthemum() ? 1.2 : rng_.Uniform(1.6, 2.4);
    p.start_in_world = l.base_in_world;
    double distance = 0.0;
    const Eigen::Vector3d vine = NearestVinePoint(l.base_in_world, &distance);
    if (!Chrysanthemum() && distance < 150.0) {
      p.end_in_world = vine - Eigen::Vector3d::UnitZ() * rng_.Uniform(20.0, 70.0);
    } else {
      p.end_in_world = l.base_in_world - l.tip_direction_in_world * (Chrysanthemum() ? 12.0 : 40.0) -
                       l.normal_in_world * 5.0;
    }
    world_.stems.push_back(p);
  }

  void PlaceLeaves() {
    const int count = rng_.Int(o_.min_leaves, o_.max_leaves);
    const double w = camera_.width, h = camera_.height;
    const double far = Chrysanthemum() ? std::max(o_.depth_max_mm + 60.0, eye_.z() - 40.0)
                                       : o_.depth_max_mm + 250.0;
    for (int i = 0; i < count; ++i) {
      Leaf leaf = DrawLeaf();
      const Eigen::Vector2d px(rng_.Uniform(-0.15 * w, 1.15 * w), rng_.Uniform(-0.15 * h, 1.15 * h));
      double depth = rng_.Uniform(o_.depth_min_mm - 30.0, far);
      OrientLeaf(&leaf, ToWorld(camera_.BackProject(px, depth)), 65.0);
      // Background leaves never hide a flower: push them behind (occluders come later, on purpose).
      bool ok = true;
      for (int pass = 0; pass < 3 && ok; ++pass) {
        bool moved = false;
        for (const Flower& f : world_.flowers) {
          if (InFrontOf(leaf, f) || CutsFlower(leaf, f)) {
            const double fz = ToCamera(f.pistil_in_world).z();
            depth = std::max(depth, fz + f.petal_radius_mm + rng_.Uniform(15.0, 70.0));
            const Eigen::Vector3d centre = ToWorld(camera_.BackProject(px, depth));
            leaf.base_in_world = centre - leaf.tip_direction_in_world * (0.45 * leaf.length_mm);
            moved = true;
          }
        }
        if (!moved) break;
        if (pass == 2) ok = false;
      }
      for (const Flower& f : world_.flowers) ok = ok && !CutsFlower(leaf, f) && !InFrontOf(leaf, f);
      if (!ok) continue;
      world_.leaves.push_back(leaf);
      AddPetiole(leaf);
    }
  }

  // Share of flower `f` (sample points over its petal disc, as the framing camera sees it) that
  // leaf `l` hides.
  double Coverage(const Leaf& l, const Flower& f) const {
    World probe;
    probe.leaves.push_back(l);
    const internal::CompiledScene scene = internal::CompileScene(probe);
    const Eigen::Vector3d centre = f.RingCentreInWorld() - 0.5 * f.ring_offset_mm * f.axis_in_world;
    const Eigen::Vector3d e1 = internal::Perpendicular(f.axis_in_world);
    const Eigen::Vector3d e2 = f.axis_in_world.cross(e1);
    int hidden = 0, total = 0;
    for (int ring = 0; ring <= 3; ++ring) {
      const int count = ring == 0 ? 1 : 8 * ring;
      for (int k = 0; k < count; ++k) {
        const double a = 2.0 * M_PI * k / count;
        const Eigen::Vector3d p = centre + f.petal_radius_mm * ring / 3.5 *
                                               (std::cos(a) * e1 + std::sin(a) * e2);
        const Eigen::Vector3d ray = p - eye_;
        const internal::Hit hit = internal::TraceAll(
            scene, internal::Vec3(eye_), internal::Normalized(internal::Vec3(ray)));
        ++total;
        if (hit.prim >= 0 && hit.t < ray.norm()) ++hidden;
      }
    }
    return static_cast<double>(hidden) / total;
  }

  // Leaves deliberately in front of some flowers, hiding part (15-65 %) of them and little of
  // the others.
  void PlaceOccluders() {
    for (const Flower& f : world_.flowers) {
      if (!rng_.Chance(o_.occluded_share)) continue;
      for (int attempt = 0; attempt < 12; ++attempt) {
        Leaf leaf = DrawLeaf();
        const double scale = rng_.Uniform(0.45, 0.8);  // leaves near the flowers are young ones
        leaf.length_mm *= scale;
        leaf.width_mm *= scale;
        const Eigen::Vector3d fc = ToCamera(f.pistil_in_world);
        const double depth = std::max(fc.z() - rng_.Uniform(10.0, 40.0), 60.0);
        const double leaf_r = 0.42 * std::min(leaf.length_mm, leaf.width_mm);
        const double flower_r = f.petal_radius_mm * depth / fc.z();
        const double offset = leaf_r + flower_r * rng_.Uniform(-0.5, 0.6);
        const double a = rng_.Uniform(0.0, 2.0 * M_PI);
        const Eigen::Vector3d centre_cam =
            fc * (depth / fc.z()) + Eigen::Vector3d(std::cos(a), std::sin(a), 0.0) * offset;
        OrientLeaf(&leaf, ToWorld(centre_cam), 40.0);
        bool ok = true;
        for (const Flower& g : world_.flowers) {
          if (!ok) break;
          const double covered = Coverage(leaf, g);
          ok = !CutsFlower(leaf, g) &&
               (&g == &f ? covered >= 0.15 && covered <= 0.65 : covered <= 0.1);
        }
        if (!ok) continue;
        world_.leaves.push_back(leaf);
        AddPetiole(leaf);
        break;
      }
    }
  }

  // Beams of the greenhouse roof above everything: they stripe the plants with shadow.
  void PlaceGreenhouseFrame() {
    const Eigen::Vector3d sun = world_.lighting.direction_to_sun_in_world;
    Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(Eigen::Vector3d(sun.x(), sun.y(), 0.0));
    if (along.norm() < 1e-3) along = Eigen::Vector3d::UnitX();
    along.normalize();
    const Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(along);
    const double height = std::max(eye_.z(), 1500.0) + rng_.Uniform(300.0, 700.0);
    const double spacing = rng_.Uniform(120.0, 300.0);
    const double radius = rng_.Uniform(12.0, 28.0);
    const int beams = rng_.Int(10, 16);
    // Centre the beams on where the sun's rays through the flowers cross the beam height.
    Eigen::Vector3d centre = eye_;
    if (!world_.flowers.empty()) {
      centre = Eigen::Vector3d::Zero();
      for (const Flower& f : world_.flowers) centre += f.pistil_in_world;
      centre /= static_cast<double>(world_.flowers.size());
    }
    const double lift = (height - centre.z()) / std::max(sun.z(), 0.2);
    const Eigen::Vector3d hub = centre + sun * lift;
    for (int i = 0; i < beams; ++i) {
      const double offset = (i - 0.5 * (beams - 1)) * spacing + rng_.Uniform(-20.0, 20.0);
      Stem s;
      s.kind = StemKind::kStructure;
      s.radius_mm = radius;
      s.color = {0.45f, 0.45f, 0.47f};
      const Eigen::Vector3d mid = Eigen::Vector3d(hub.x(), hub.y(), height) + across * offset;
      s.start_in_world = mid - along * 3000.0;
      s.end_in_world = mid + along * 3000.0;
      world_.stems.push_back(s);
    }
  }

  const SceneOptions& o_;
  SceneRng rng_;
  const calibration::CameraModel& camera_;
  Rigid3 camera_from_world_;
  Rigid3 world_from_camera_;
  Eigen::Vector3d eye_;
  Eigen::Vector3d view_horizontal_;
  Rgb stem_color_;
  std::vector<Eigen::Vector3d> vines_;  // the first vines_.size() stems are the vines
  World world_;
};

}  // namespace

SceneOptions SceneOptions::ForSpecies(vision::Species species) {
  SceneOptions o;
  o.species = species;
  if (species == vision::Species::kChrysanthemum) {
    o.min_flowers = 6;
    o.max_flowers = 16;
    o.depth_min_mm = 150.0;
    o.depth_max_mm = 600.0;
    o.tilt_min_deg = 0.0;
    o.tilt_max_deg = 40.0;
    o.petal_radius_min_mm = 14.0;
    o.petal_radius_max_mm = 22.0;
    o.image_margin_px = 30.0;
    o.occluded_share = 0.3;
    o.overlap_share = 0.3;
    o.min_leaves = 45;
    o.max_leaves = 90;
  }
  return o;
}

Status SceneOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  if (min_flowers < 0 || max_flowers < min_flowers || max_flowers > 500) {
    return Invalid("flower counts need 0 <= min <= max <= 500, got " + std::to_string(min_flowers) +
                   ".." + std::to_string(max_flowers));
  }
  if (!InRange(depth_min_mm, 30.0, 20000.0) || !InRange(depth_max_mm, depth_min_mm, 20000.0)) {
    return Invalid("depth range needs 30 <= min <= max <= 20000 mm");
  }
  if (!InRange(tilt_min_deg, 0.0, 85.0) || !InRange(tilt_max_deg, tilt_min_deg, 85.0)) {
    return Invalid("tilt range needs 0 <= min <= max <= 85 degrees");
  }
  if (!InRange(petal_radius_min_mm, 1.0, 200.0) ||
      !InRange(petal_radius_max_mm, petal_radius_min_mm, 200.0)) {
    return Invalid("petal radius range needs 1 <= min <= max <= 200 mm");
  }
  if (!InRange(image_margin_px, 0.0, 0.45 * std::min(camera.width, camera.height))) {
    return Invalid("image margin must be >= 0 and below 45% of the image's smaller side");
  }
  if (!InRange(occluded_share, 0.0, 1.0) || !InRange(overlap_share, 0.0, 1.0)) {
    return Invalid("occluded and overlap shares must be in [0, 1]");
  }
  if (min_leaves < 0 || max_leaves < min_leaves || max_leaves > 5000) {
    return Invalid("leaf counts need 0 <= min <= max <= 5000");
  }
  if (!InRange(max_defocus_px, 0.0, 10.0) || !InRange(max_motion_blur_px, 0.0, 30.0)) {
    return Invalid("blur limits need 0 <= defocus <= 10 px and 0 <= motion <= 30 px");
  }
  if (framing_camera_from_world) {
    const Rigid3& p = *framing_camera_from_world;
    if (!p.translation.allFinite() || !p.rotation.coeffs().allFinite()) {
      return Invalid("framing camera pose must be finite");
    }
  }
  return Status::Ok();
}

Rigid3 DefaultFramingPose(vision::Species species) {
  if (species == vision::Species::kChrysanthemum) {
    return LookAt(Eigen::Vector3d(0, 0, 750), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitY());
  }
  return LookAt(Eigen::Vector3d(0, 0, 900), Eigen::Vector3d(0, 1000, 900), Eigen::Vector3d::UnitZ());
}

Expected<World> GenerateWorld(const SceneOptions& options, uint64_t seed) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  Builder builder(options, seed);
  World world = builder.Build();
  ANTHESIS_RETURN_IF_ERROR(world.Validate());
  return world;
}

}  // namespace anthesis::robot::sim
