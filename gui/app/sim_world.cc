#include "gui/app/sim_world.h"

#include "robot/sim/scene_generator.h"

namespace anthesis::gui {

void PositionBoard::Set(const AxisPositions& position) {
  std::lock_guard lock(mutex_);
  position_ = position;
}

AxisPositions PositionBoard::Get() const {
  std::lock_guard lock(mutex_);
  return position_;
}

Expected<SimWorld> GenerateSimWorld(const robot::RigProfile& profile,
                                    const robot::CameraProfile& camera,
                                    vision::Species species,
                                    uint64_t seed) {
  const Rigid3 gantry_from_camera = GantryFromCamera(camera, HomePositions(profile));
  // The sim world stands on Z = 0. A camera looking down sees a bed ~750 mm below it (paper H's
  // layout); a camera looking sideways sees plants standing on the rig's floor (gantry z = 0).
  const Eigen::Vector3d optical_axis = gantry_from_camera.rotation * Eigen::Vector3d::UnitZ();
  const double ground_z = optical_axis.z() < -0.7 ? gantry_from_camera.translation.z() - 750.0 : 0.0;
  SimWorld out;
  out.gantry_from_world = Rigid3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, ground_z));
  robot::sim::SceneOptions options = robot::sim::SceneOptions::ForSpecies(species);
  options.camera = ProfileCameraModel(camera);
  options.framing_camera_from_world = gantry_from_camera.Inverse() * out.gantry_from_world;
  auto world = robot::sim::GenerateWorld(options, seed);
  if (!world.ok()) return world.error();
  out.world = std::make_shared<const robot::sim::World>(std::move(world).value());
  out.key = profile.name + "/" + camera.name + "/" + vision::SpeciesName(species) + "/" + std::to_string(seed);
  return out;
}

}  // namespace anthesis::gui
