// The simulated rig's world: plants and flowers generated from a seed in front of the rig's
// camera, placed in the gantry frame, and the gantry position the simulated camera renders from.
// The world is generated once per (rig, species, seed) and shared read-only with the camera
// thread; the position board is written by the UI thread and read by the camera thread.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"
#include "gui/app/rig_geometry.h"
#include "robot/rig_profile.h"
#include "robot/sim/world.h"

namespace anthesis::gui {

// The gantry's latest reported position, shared with the simulated camera's thread.
class PositionBoard {
 public:
  void Set(const AxisPositions& position);
  AxisPositions Get() const;

 private:
  mutable std::mutex mutex_;
  AxisPositions position_;
};

struct SimWorld {
  std::shared_ptr<const robot::sim::World> world;
  Rigid3 gantry_from_world;  // the sim world's frame (ground at Z = 0) in the gantry frame
  std::string key;           // what it was generated for
};

// A world for the rig's `camera`, framed by that camera at the gantry's home position.
Expected<SimWorld> GenerateSimWorld(const robot::RigProfile& profile,
                                    const robot::CameraProfile& camera,
                                    vision::Species species,
                                    uint64_t seed);

}  // namespace anthesis::gui
