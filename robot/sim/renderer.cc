#include "robot/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "robot/sim/internal/parallel.h"
#include "robot/sim/internal/post_process.h"
#include "robot/sim/internal/ray_table.h"
#include "robot/sim/internal/scene_geometry.h"
#include "robot/sim/internal/shading.h"
#include "robot/sim/internal/sim_math.h"

namespace anthesis::robot::sim {

namespace internal {
// What PreparedScene holds. Never moved once made (scene points into world).
struct PreparedData {
  explicit PreparedData(const World& w) : world(w) {}
  PreparedData(const PreparedData&) = delete;
  PreparedData& operator=(const PreparedData&) = delete;
  World world;
  CompiledScene scene;
  ShadowMap shadows;
};
}  // namespace internal

using internal::Candidate;
using internal::CompiledScene;
using internal::Hit;
using internal::PrimKind;
using internal::RayTable;
using internal::Vec3;

Status RenderOptions::Validate() const {
  if (edge_samples < 1 || edge_samples > 8) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "render edge_samples must be in [1, 8], got " + std::to_string(edge_samples));
  }
  if (chessboard_edge_samples < 1 || chessboard_edge_samples > 16) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "render chessboard_edge_samples must be in [1, 16], got " +
                         std::to_string(chessboard_edge_samples));
  }
  if (shadow_map_size != 0 && (shadow_map_size < 64 || shadow_map_size > 4096)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "render shadow_map_size must be 0 (no shadows) or in [64, 4096], got " +
                         std::to_string(shadow_map_size));
  }
  if (threads < 0) {
    return MakeError(ErrorCode::kInvalidArgument, "render threads must be >= 0");
  }
  return Status::Ok();
}

namespace {

bool PoseIsFinite(const Rigid3& pose) {
  return pose.translation.allFinite() && pose.rotation.coeffs().allFinite() &&
         std::abs(pose.rotation.norm() - 1.0) < 1e-6;
}

uint64_t HashPose(uint64_t seed, const Rigid3& pose) {
  uint64_t h = internal::SplitMix64(seed);
  const double values[7] = {pose.translation.x(), pose.translation.y(), pose.translation.z(),
                            pose.rotation.w(),    pose.rotation.x(),    pose.rotation.y(),
                            pose.rotation.z()};
  for (double v : values) {
    uint64_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    h = internal::SplitMix64(h ^ bits);
  }
  return h;
}

struct FlowerCounts {
  std::vector<int64_t> unoccluded, visible, stamen, stamen_x, stamen_y;
  explicit FlowerCounts(size_t n)
      : unoccluded(n, 0), visible(n, 0), stamen(n, 0), stamen_x(n, 0), stamen_y(n, 0) {}
};

// Flowers tested per tile (more than this overlapping one 16 x 16 px tile are not drawn there).
constexpr int kMaxFlowersPerTile = 256;

// Everything one view needs to cast rays.
struct ViewSetup {
  const CompiledScene* scene = nullptr;
  const RayTable* rays = nullptr;
  Vec3 origin;                       // camera centre in the world
  internal::Frame3 camera_to_world;  // rotation only
  // Per tile: flowers (always tested in full, for the unoccluded counts) and the rest sorted by
  // distance, so the loop stops once the nearest hit is closer than anything left.
  std::vector<std::vector<Candidate>> tile_flowers;
  std::vector<std::vector<Candidate>> tile_others;

  // Casts the ray through pixel coordinates (px, py) of tile `tile`. Fills the nearest hit, the
  // world ray direction and the camera z per unit distance along it. With kCountFlowers, calls
  // on_flower(index) for every flower the ray meets at any depth (so flowers are never pruned).
  template <bool kCountFlowers, typename OnFlower>
  bool Trace(int tile, float px, float py, Hit* hit, Vec3* dir, float* z_per_t,
             OnFlower&& on_flower) const {
    float nx, ny;
    if (!rays->At(px, py, &nx, &ny)) return false;
    const float inv = 1.f / std::sqrt(nx * nx + ny * ny + 1.f);
    const Vec3 d_cam(nx * inv, ny * inv, inv);
    *dir = camera_to_world.Rotate(d_cam);
    *z_per_t = inv;
    const auto& flowers = tile_flowers[static_cast<size_t>(tile)];
    const auto& others = tile_others[static_cast<size_t>(tile)];
    int hit_flowers[kMaxFlowersPerTile];
    int n_hit = 0;
    const int n_flowers = std::min(static_cast<int>(flowers.size()), kMaxFlowersPerTile);
    internal::TraceCandidates(*scene, flowers.data(), n_flowers, others.data(),
                              static_cast<int>(others.size()), origin, *dir, 1e-3f, kCountFlowers,
                              hit, hit_flowers, &n_hit);
    if constexpr (kCountFlowers) {
      for (int i = 0; i < n_hit; ++i) on_flower(hit_flowers[i]);
    }
    return true;
  }
};

ViewSetup SetUpView(const CompiledScene& scene, const RayTable& rays,
                    const Rigid3& camera_from_world) {
  ViewSetup view;
  view.scene = &scene;
  view.rays = &rays;
  const Rigid3 world_from_camera = camera_from_world.Inverse();
  const Eigen::Matrix3d r_wc = world_from_camera.RotationMatrix();
  view.origin = Vec3(world_from_camera.translation);
  view.camera_to_world.r0 = Vec3(Eigen::Vector3d(r_wc.row(0).transpose()));
  view.camera_to_world.r1 = Vec3(Eigen::Vector3d(r_wc.row(1).transpose()));
  view.camera_to_world.r2 = Vec3(Eigen::Vector3d(r_wc.row(2).transpose()));
  view.tile_flowers.resize(rays.tiles.size());
  view.tile_others.resize(rays.tiles.size());
  const Eigen::Matrix3d r_cw = camera_from_world.RotationMatrix();
  internal::Frame3 camera_from_world_f;
  camera_from_world_f.r0 = Vec3(Eigen::Vector3d(r_cw.row(0).transpose()));
  camera_from_world_f.r1 = Vec3(Eigen::Vector3d(r_cw.row(1).transpose()));
  camera_from_world_f.r2 = Vec3(Eigen::Vector3d(r_cw.row(2).transpose()));
  camera_from_world_f.t = Vec3(camera_from_world.translation);
  for (int i = 0; i < static_cast<int>(scene.prims.size()); ++i) {
    const internal::ImageBounds b = internal::PrimImageBounds(scene, i, camera_from_world_f);
    if (b.nowhere) continue;
    const bool flower = scene.prims[static_cast<size_t>(i)].kind == PrimKind::kFlower;
    for (size_t t = 0; t < rays.tiles.size(); ++t) {
      const internal::TileBounds& tb = rays.tiles[t];
      if (!b.everywhere && !(tb.valid && tb.x_hi >= b.x_lo && tb.x_lo <= b.x_hi &&
                             tb.y_hi >= b.y_lo && tb.y_lo <= b.y_hi)) {
        continue;
      }
      (flower ? view.tile_flowers : view.tile_others)[t].push_back({i, b.near});
    }
  }
  auto by_distance = [](const Candidate& a, const Candidate& b) {
    return a.near < b.near || (a.near == b.near && a.prim < b.prim);
  };
  for (auto& list : view.tile_others) std::sort(list.begin(), list.end(), by_distance);
  for (auto& list : view.tile_flowers) std::sort(list.begin(), list.end(), by_distance);
  return view;
}

uint32_t KeyOf(const Hit& hit) {
  return hit.prim < 0 ? 0u : (static_cast<uint32_t>(hit.prim + 1) << 8) | hit.sub;
}

double OrientationDeg(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  double deg = std::atan2(b.y() - a.y(), b.x() - a.x()) * 180.0 / M_PI;
  if (deg <= -180.0) deg += 360.0;
  return deg;
}

}  // namespace

const World& PreparedScene::world() const { return data_->world; }

SceneRenderer::SceneRenderer(const calibration::CameraModel& camera, const RenderOptions& options,
                             std::shared_ptr<const internal::RayTable> rays)
    : camera_(camera), options_(options), rays_(std::move(rays)) {}

Expected<SceneRenderer> SceneRenderer::Create(const calibration::CameraModel& camera,
                                              const RenderOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (camera.width > 8192 || camera.height > 8192) {
    return MakeError(ErrorCode::kInvalidArgument, "render image size above 8192 px is not supported");
  }
  auto rays = std::make_shared<const RayTable>(RayTable::Build(camera, options.threads));
  return SceneRenderer(camera, options, std::move(rays));
}

ViewTruth SceneRenderer::ProjectTruth(const World& world, const Rigid3& camera_from_world) const {
  ViewTruth truth;
  truth.camera = camera_;
  truth.camera_from_world = camera_from_world;
  truth.light = world.lighting.preset;
  const Eigen::Vector3d camera_centre = camera_from_world.Inverse().translation;
  const Eigen::Matrix3d r_cw = camera_from_world.RotationMatrix();
  for (const Flower& f : world.flowers) {
    FlowerViewTruth t;
    t.id = f.id;
    t.species = f.species;
    t.pistil_in_world = f.pistil_in_world;
    t.ring_centre_in_world = f.RingCentreInWorld();
    t.axis_in_world = f.axis_in_world.normalized();
    t.pistil_in_camera = camera_from_world * t.pistil_in_world;
    t.ring_centre_in_camera = camera_from_world * t.ring_centre_in_world;
    t.axis_in_camera = r_cw * t.axis_in_world;
    t.petal_radius_mm = f.petal_radius_mm;
    t.ring_offset_mm = f.ring_offset_mm;
    t.pistil_px = camera_.Project(t.pistil_in_camera);
    t.centre_px = camera_.Project(t.ring_centre_in_camera);
    t.arrow_length_px = (t.centre_px - t.pistil_px).norm();
    t.orientation_deg = OrientationDeg(t.pistil_px, t.centre_px);
    const Eigen::Vector3d to_camera = (camera_centre - f.pistil_in_world).normalized();
    t.tilt_deg = std::acos(std::clamp(t.axis_in_world.dot(to_camera), -1.0, 1.0)) * 180.0 / M_PI;
    t.pistil_in_image = t.pistil_px.allFinite() && camera_.InImage(t.pistil_px);
    truth.flowers.push_back(t);
  }
  if (world.chessboard) {
    const ChessboardTarget& board = *world.chessboard;
    ChessboardViewTruth cb;
    cb.inner_cols = board.inner_cols;
    cb.inner_rows = board.inner_rows;
    cb.square_mm = board.square_mm;
    cb.camera_from_board = camera_from_world * board.world_from_board;
    cb.all_corners_in_image = true;
    for (const Eigen::Vector3d& corner : board.CornersInBoard()) {
      const Eigen::Vector2d px = camera_.Project(cb.camera_from_board * corner);
      cb.all_corners_in_image = cb.all_corners_in_image && px.allFinite() && camera_.InImage(px);
      cb.corners_px.push_back(px);
    }
    truth.chessboard = cb;
  }
  return truth;
}

Expected<PreparedScene> SceneRenderer::Prepare(const World& world) const {
  ANTHESIS_RETURN_IF_ERROR(world.Validate());
  auto data = std::make_shared<internal::PreparedData>(world);
  data->scene = internal::CompileScene(data->world);
  const Lighting& light = data->world.lighting;
  const Vec3 to_sun = internal::Normalized(Vec3(light.direction_to_sun_in_world));
  const float sun_level = std::max({light.sun.r, light.sun.g, light.sun.b});
  if (sun_level > 0.f && options_.shadow_map_size > 0) {
    data->shadows = internal::ShadowMap::Build(data->scene, to_sun, options_.shadow_map_size,
                                               static_cast<float>(light.shadow_softness_mm),
                                               options_.threads);
  }
  PreparedScene prepared;
  prepared.data_ = std::move(data);
  return prepared;
}

Expected<RenderedView> SceneRenderer::Render(const World& world,
                                             const Rigid3& camera_from_world) const {
  auto prepared = Prepare(world);
  if (!prepared.ok()) return prepared.error();
  return Render(*prepared, camera_from_world);
}

Expected<RenderedView> SceneRenderer::Render(const PreparedScene& prepared,
                                             const Rigid3& camera_from_world) const {
  if (!prepared.data_) return MakeError(ErrorCode::kInvalidArgument, "scene was not prepared");
  if (!PoseIsFinite(camera_from_world)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "camera_from_world must have a finite translation and a unit quaternion");
  }
  const World& world = prepared.data_->world;
  const CompiledScene& scene = prepared.data_->scene;
  const internal::ShadeContext ctx =
      internal::ShadeContext::FromWorld(scene, prepared.data_->shadows);
  const RayTable& rays = *rays_;
  const ViewSetup view = SetUpView(scene, rays, camera_from_world);

  const int width = camera_.width, height = camera_.height;
  cv::Mat linear(height, width, CV_32FC3, cv::Scalar::all(0));
  cv::Mat depth(height, width, CV_32F, cv::Scalar(0));
  cv::Mat instance(height, width, CV_16U, cv::Scalar(0));
  cv::Mat parts(height, width, CV_8U, cv::Scalar(0));
  std::vector<uint32_t> keys(static_cast<size_t>(width) * static_cast<size_t>(height), 0u);

  std::vector<bool> prim_is_board(scene.prims.size(), false);
  for (size_t i = 0; i < scene.prims.size(); ++i) {
    prim_is_board[i] = scene.prims[i].kind == PrimKind::kBoard;
  }
  const size_t n_flowers = world.flowers.size();
  const int n_tiles = static_cast<int>(rays.tiles.size());
  const int workers = internal::WorkerCount(n_tiles, options_.threads);
  std::vector<FlowerCounts> counts(static_cast<size_t>(workers), FlowerCounts(n_flowers));

  auto tile_range = [&](int tile, int* x0, int* x1, int* y0, int* y1) {
    const int tx = tile % rays.tiles_x, ty = tile / rays.tiles_x;
    *x0 = tx * RayTable::kTile;
    *y0 = ty * RayTable::kTile;
    *x1 = std::min(*x0 + RayTable::kTile, width);
    *y1 = std::min(*y0 + RayTable::kTile, height);
  };

  // Pass 1: one ray per pixel centre: colour, depth, labels, edge keys, flower pixel counts.
  internal::ParallelFor(n_tiles, options_.threads, [&](int tile, int worker) {
    FlowerCounts& c = counts[static_cast<size_t>(worker)];
    int x0, x1, y0, y1;
    tile_range(tile, &x0, &x1, &y0, &y1);
    for (int y = y0; y < y1; ++y) {
      auto* lin = linear.ptr<cv::Vec3f>(y);
      auto* dep = depth.ptr<float>(y);
      auto* ins = instance.ptr<uint16_t>(y);
      auto* prt = parts.ptr<uint8_t>(y);
      for (int x = x0; x < x1; ++x) {
        Hit hit;
        Vec3 dir;
        float z_per_t = 0.f;
        if (!view.Trace<true>(tile, static_cast<float>(x), static_cast<float>(y), &hit, &dir,
                              &z_per_t,
                              [&](int flower) { ++c.unoccluded[static_cast<size_t>(flower)]; })) {
          continue;  // outside the lens model: black
        }
        const Vec3 rad = internal::Shade(ctx, hit, view.origin, dir);
        lin[x] = cv::Vec3f(rad.z, rad.y, rad.x);
        keys[static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)] = KeyOf(hit);
        if (hit.prim < 0) continue;
        dep[x] = hit.t * z_per_t;
        prt[x] = static_cast<uint8_t>(hit.part);
        const internal::Prim& prim = scene.prims[static_cast<size_t>(hit.prim)];
        if (prim.kind == PrimKind::kFlower) {
          const auto f = static_cast<size_t>(prim.index);
          ins[x] = static_cast<uint16_t>(world.flowers[f].id);
          ++c.visible[f];
          if (hit.part == Part::kStamen) {
            ++c.stamen[f];
            c.stamen_x[f] += x;
            c.stamen_y[f] += y;
          }
        }
      }
    }
  });

  // Pass 2: supersample the pixels whose neighbourhood shows more than one surface.
  internal::ParallelFor(n_tiles, options_.threads, [&](int tile, int) {
    int x0, x1, y0, y1;
    tile_range(tile, &x0, &x1, &y0, &y1);
    for (int y = y0; y < y1; ++y) {
      auto* lin = linear.ptr<cv::Vec3f>(y);
      for (int x = x0; x < x1; ++x) {
        const uint32_t key = keys[static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)];
        bool edge = false, board = false, other_surface = false;
        auto is_board = [&](uint32_t k) {
          return k != 0u && prim_is_board[static_cast<size_t>((k >> 8) - 1)];
        };
        static constexpr int kNeighbours[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        for (const auto& d : kNeighbours) {
          const int xx = x + d[0], yy = y + d[1];
          if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
          const uint32_t k = keys[static_cast<size_t>(yy) * static_cast<size_t>(width) + static_cast<size_t>(xx)];
          if (k != key) {
            edge = true;
            other_surface = other_surface || (k >> 8) != (key >> 8);
            board = board || is_board(k) || is_board(key);
          }
        }
        if (!edge) continue;
        // Edges between parts of one object (petal over petal) get at most 2 x 2 samples.
        const int n = board ? options_.chessboard_edge_samples
                            : (other_surface ? options_.edge_samples
                                             : std::min(options_.edge_samples, 2));
        if (n <= 1) continue;
        // Trace every sample but shade each distinct surface once (at its first sample),
        // weighted by its share of the samples: geometry is exact, texture is per surface.
        constexpr int kMaxSurfaces = 6;
        uint32_t surface_key[kMaxSurfaces];
        int surface_count[kMaxSurfaces];
        Hit surface_hit[kMaxSurfaces];
        Vec3 surface_dir[kMaxSurfaces];
        int surfaces = 0, valid = 0;
        Vec3 extra(0.f, 0.f, 0.f);  // samples beyond kMaxSurfaces distinct surfaces
        for (int sy = 0; sy < n; ++sy) {
          for (int sx = 0; sx < n; ++sx) {
            const float px = static_cast<float>(x) - 0.5f + (static_cast<float>(sx) + 0.5f) / static_cast<float>(n);
            const float py = static_cast<float>(y) - 0.5f + (static_cast<float>(sy) + 0.5f) / static_cast<float>(n);
            Hit hit;
            Vec3 dir;
            float z_per_t;
            if (!view.Trace<false>(tile, px, py, &hit, &dir, &z_per_t, [](int) {})) continue;
            ++valid;
            const uint32_t k = KeyOf(hit);
            int s = 0;
            while (s < surfaces && surface_key[s] != k) ++s;
            if (s < surfaces) {
              ++surface_count[s];
            } else if (surfaces < kMaxSurfaces) {
              surface_key[surfaces] = k;
              surface_count[surfaces] = 1;
              surface_hit[surfaces] = hit;
              surface_dir[surfaces] = dir;
              ++surfaces;
            } else {
              extra += internal::Shade(ctx, hit, view.origin, dir);
            }
          }
        }
        if (valid > 0) {
          Vec3 sum = extra;
          for (int s = 0; s < surfaces; ++s) {
            sum += internal::Shade(ctx, surface_hit[s], view.origin, surface_dir[s]) *
                   static_cast<float>(surface_count[s]);
          }
          const Vec3 avg = sum * (1.f / static_cast<float>(valid));
          lin[x] = cv::Vec3f(avg.z, avg.y, avg.x);
        }
      }
    }
  });

  RenderedView out;
  out.image = internal::DevelopImage(linear, depth, world.imaging, options_.sensor_effects,
                                     HashPose(world.seed, camera_from_world), options_.threads);
  out.instance_mask = instance;
  out.part_mask = parts;
  out.depth_mm = depth;
  out.truth = ProjectTruth(world, camera_from_world);

  // Merge the per-worker counts in worker order (integer sums: order-independent anyway).
  FlowerCounts total(n_flowers);
  for (const FlowerCounts& c : counts) {
    for (size_t f = 0; f < n_flowers; ++f) {
      total.unoccluded[f] += c.unoccluded[f];
      total.visible[f] += c.visible[f];
      total.stamen[f] += c.stamen[f];
      total.stamen_x[f] += c.stamen_x[f];
      total.stamen_y[f] += c.stamen_y[f];
    }
  }
  // Bounding boxes of the visible pixels, from the mask.
  std::vector<cv::Rect> boxes(n_flowers);
  std::vector<int> id_to_index(n_flowers + 1, -1);
  for (size_t f = 0; f < n_flowers; ++f) id_to_index[static_cast<size_t>(world.flowers[f].id)] = static_cast<int>(f);
  {
    std::vector<int> x_lo(n_flowers, width), x_hi(n_flowers, -1), y_lo(n_flowers, height),
        y_hi(n_flowers, -1);
    for (int y = 0; y < height; ++y) {
      const auto* ins = instance.ptr<uint16_t>(y);
      for (int x = 0; x < width; ++x) {
        if (ins[x] == 0) continue;
        const int f = id_to_index[ins[x]];
        x_lo[static_cast<size_t>(f)] = std::min(x_lo[static_cast<size_t>(f)], x);
        x_hi[static_cast<size_t>(f)] = std::max(x_hi[static_cast<size_t>(f)], x);
        y_lo[static_cast<size_t>(f)] = std::min(y_lo[static_cast<size_t>(f)], y);
        y_hi[static_cast<size_t>(f)] = std::max(y_hi[static_cast<size_t>(f)], y);
      }
    }
    for (size_t f = 0; f < n_flowers; ++f) {
      if (x_hi[f] >= 0) boxes[f] = cv::Rect(x_lo[f], y_lo[f], x_hi[f] - x_lo[f] + 1, y_hi[f] - y_lo[f] + 1);
    }
  }
  for (size_t f = 0; f < n_flowers; ++f) {
    FlowerViewTruth& t = out.truth.flowers[f];
    t.visible_pixels = static_cast<int>(total.visible[f]);
    t.unoccluded_pixels = static_cast<int>(total.unoccluded[f]);
    t.visible_fraction = t.unoccluded_pixels > 0
                             ? static_cast<double>(t.visible_pixels) / t.unoccluded_pixels
                             : 0.0;
    t.bbox = boxes[f];
    t.stamen_visible_pixels = static_cast<int>(total.stamen[f]);
    if (total.stamen[f] > 0) {
      t.stamen_centroid_px = Eigen::Vector2d(static_cast<double>(total.stamen_x[f]),
                                             static_cast<double>(total.stamen_y[f])) /
                             static_cast<double>(total.stamen[f]);
    }
    // Is the pistil the first thing on the ray through it?
    const Eigen::Vector3d dir_world = (t.pistil_in_world - camera_from_world.Inverse().translation);
    if (t.pistil_in_image && t.pistil_in_camera.z() > 0) {
      const Hit hit = internal::TraceAll(scene, view.origin, internal::Normalized(Vec3(dir_world)));
      t.pistil_visible = hit.prim >= 0 &&
                         scene.prims[static_cast<size_t>(hit.prim)].kind == PrimKind::kFlower &&
                         scene.prims[static_cast<size_t>(hit.prim)].index == static_cast<int>(f) &&
                         (hit.part == Part::kPistil || hit.part == Part::kStamen);
    }
  }
  return out;
}

Expected<RenderedView> RenderView(const World& world, const calibration::CameraModel& camera,
                                  const Rigid3& camera_from_world, const RenderOptions& options) {
  auto renderer = SceneRenderer::Create(camera, options);
  if (!renderer.ok()) return renderer.error();
  return renderer->Render(world, camera_from_world);
}

}  // namespace anthesis::robot::sim
