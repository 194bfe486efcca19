#include "gui/app/frame_sources.h"

#include "robot/sim_camera_source.h"

namespace anthesis::gui {

bool IsSimulatedSpec(const std::string& spec) { return spec == "sim" || spec.rfind("sim:", 0) == 0; }

std::string SimulatedCameraName(const std::string& spec) { return spec.size() > 4 ? spec.substr(4) : ""; }

Status CheckSourceSpec(const std::string& spec) {
  if (IsSimulatedSpec(spec)) return Status::Ok();
  auto parsed = robot::ParseCameraSourceSpec(spec);
  if (!parsed.ok()) return parsed.error();
  return parsed->Validate();
}

Expected<std::unique_ptr<robot::CameraSource>> OpenFrameSource(const std::string& spec,
                                                               const SimCameraRequest& sim,
                                                               SimWorld* world) {
  if (!IsSimulatedSpec(spec)) {
    auto parsed = robot::ParseCameraSourceSpec(spec);
    if (!parsed.ok()) return parsed.error();
    return robot::OpenCameraSource(*parsed);
  }
  if (!sim.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile for the simulated camera");
  const std::string name = SimulatedCameraName(spec);
  const robot::CameraProfile* camera = name.empty() ? (sim.profile->cameras.empty() ? nullptr : &sim.profile->cameras[0])
                                                    : sim.profile->FindCamera(name);
  if (camera == nullptr) {
    std::string known;
    for (const auto& c : sim.profile->cameras) known += (known.empty() ? "" : ", ") + c.name;
    return MakeError(ErrorCode::kNotFound, "the rig has no camera '" + name + "' (" + known + ")");
  }
  const std::string key = sim.profile->name + "/" + (sim.profile->cameras.empty() ? "" : sim.profile->cameras[0].name) +
                          "/" + vision::SpeciesName(sim.species) + "/" + std::to_string(sim.seed);
  // One world per rig, species and seed, framed by the rig's first camera, so every camera of a
  // stereo rig sees the same plants.
  if (!world->world || world->key != key) {
    auto generated = GenerateSimWorld(*sim.profile, sim.profile->cameras[0], sim.species, sim.seed);
    if (!generated.ok()) return generated.error();
    *world = std::move(generated).value();
    world->key = key;
  }
  robot::SimulatedCameraOptions options;
  options.fps = sim.fps;
  options.render.threads = 1;  // the other core draws the UI and runs the detector
  const Rigid3 gantry_from_world = world->gantry_from_world;
  const robot::CameraProfile camera_profile = *camera;
  auto camera_from_world = [camera_profile, gantry_from_world, board = sim.position]() {
    const AxisPositions position = board ? board->Get() : AxisPositions{};
    return GantryFromCamera(camera_profile, position).Inverse() * gantry_from_world;
  };
  auto source = robot::SimulatedCameraSource::Create(*world->world, ProfileCameraModel(*camera), camera_from_world(),
                                                     options);
  if (!source.ok()) return source.error();
  (*source)->SetPoseProvider(camera_from_world);
  return std::unique_ptr<robot::CameraSource>(std::move(source).value());
}

}  // namespace anthesis::gui
