#include "robot/sim/stereo_views.h"

#include <cmath>

namespace anthesis::robot::sim {

Rigid3 GantryMovedCamera(const Rigid3& camera_from_world, const Eigen::Vector3d& offset_in_world_mm) {
  // The centre moves by the offset: p_cam = R (p - (C + offset)) = R p + t - R offset.
  return Rigid3(camera_from_world.rotation,
                camera_from_world.translation - camera_from_world.rotation * offset_in_world_mm);
}

Rigid3 BinocularRightCamera(const Rigid3& left_camera_from_world, double baseline_mm) {
  // Right centre = left centre + baseline * left x axis, so in camera coordinates every point
  // shifts by -baseline along x.
  return Rigid3(left_camera_from_world.rotation,
                left_camera_from_world.translation - Eigen::Vector3d(baseline_mm, 0.0, 0.0));
}

namespace {

Expected<ViewPair> RenderPair(const SceneRenderer& renderer, const World& world,
                              const Rigid3& first, const Rigid3& second) {
  auto a = renderer.Render(world, first);
  if (!a.ok()) return a.error();
  auto b = renderer.Render(world, second);
  if (!b.ok()) return b.error();
  ViewPair pair;
  pair.first = std::move(a).value();
  pair.second = std::move(b).value();
  pair.second_from_first = second * first.Inverse();
  return pair;
}

}  // namespace

Expected<ViewPair> RenderGantryPair(const SceneRenderer& renderer, const World& world,
                                    const Rigid3& first_camera_from_world,
                                    const Eigen::Vector3d& offset_in_world_mm) {
  if (!offset_in_world_mm.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "gantry offset must be finite");
  }
  return RenderPair(renderer, world, first_camera_from_world,
                    GantryMovedCamera(first_camera_from_world, offset_in_world_mm));
}

Expected<ViewPair> RenderBinocularPair(const SceneRenderer& renderer, const World& world,
                                       const Rigid3& left_camera_from_world, double baseline_mm) {
  if (!std::isfinite(baseline_mm) || baseline_mm == 0.0) {
    return MakeError(ErrorCode::kInvalidArgument, "binocular baseline must be finite and non-zero");
  }
  return RenderPair(renderer, world, left_camera_from_world,
                    BinocularRightCamera(left_camera_from_world, baseline_mm));
}

}  // namespace anthesis::robot::sim
