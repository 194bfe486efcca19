// Two views of one world: a camera moved by the gantry (paper C's moving camera) and a
// binocular pair with a baseline (paper H's stereo head). Poses only, plus helpers that render
// both views with one renderer.
#pragma once

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"
#include "robot/sim/renderer.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim {

// Paper H's binocular baseline.
inline constexpr double kPaperHBaselineMm = 48.49;

// The same camera after the gantry moved it by `offset_in_world_mm` (world axes, mm); its
// orientation is unchanged.
Rigid3 GantryMovedCamera(const Rigid3& camera_from_world, const Eigen::Vector3d& offset_in_world_mm);

// The right camera of a rectified binocular head: the left camera translated by `baseline_mm`
// along the left camera's +x axis (image right), same orientation.
Rigid3 BinocularRightCamera(const Rigid3& left_camera_from_world,
                            double baseline_mm = kPaperHBaselineMm);

struct ViewPair {
  RenderedView first;   // the reference view (left, or before the move)
  RenderedView second;  // the other view (right, or after the move)
  Rigid3 second_from_first;  // camera-to-camera transform: point_in_second = T * point_in_first
};

Expected<ViewPair> RenderGantryPair(const SceneRenderer& renderer, const World& world,
                                    const Rigid3& first_camera_from_world,
                                    const Eigen::Vector3d& offset_in_world_mm);

Expected<ViewPair> RenderBinocularPair(const SceneRenderer& renderer, const World& world,
                                       const Rigid3& left_camera_from_world,
                                       double baseline_mm = kPaperHBaselineMm);

}  // namespace anthesis::robot::sim
