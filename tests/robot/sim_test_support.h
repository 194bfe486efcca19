// Small hand-built worlds for the renderer tests: one flower in front of a camera, with
// everything else switched off, so each test controls exactly what is in view.
#pragma once

#include "robot/sim/scene_generator.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim::testing {

// The camera of the hand-built worlds: at (0, -300, 500) looking along +Y, image up = +Z.
inline Rigid3 TestCameraPose() {
  return LookAt(Eigen::Vector3d(0, -300, 500), Eigen::Vector3d(0, 0, 500), Eigen::Vector3d::UnitZ());
}

inline Flower TestFlower(vision::Species species, const Eigen::Vector3d& pistil,
                         const Eigen::Vector3d& axis) {
  Flower f;
  f.id = 1;
  f.species = species;
  f.pistil_in_world = pistil;
  f.axis_in_world = axis.normalized();
  f.texture_seed = 99;
  if (species == vision::Species::kCantaloupe) {
    f.petal_radius_mm = 16;
    f.ring_offset_mm = 5;
    f.pistil_height_mm = 1.8;
    f.centre_radius_mm = 3.2;
    f.centre_half_height_mm = 3.2;
    f.petal_color = {0.85f, 0.62f, 0.04f};
    f.centre_color = {0.16f, 0.14f, 0.02f};
  } else {
    f.petal_radius_mm = 20;
    f.ring_offset_mm = 4;
    f.centre_radius_mm = 5;
    f.centre_half_height_mm = 2.2;
    f.pistil_height_mm = 2.9;
    f.petal_layers = 2;
    f.petals_per_layer = 24;
    f.petal_width_ratio = 0.075;
    f.petal_notch = 0;
    f.petal_color = {0.85f, 0.84f, 0.78f};
    f.centre_color = {0.65f, 0.38f, 0.02f};
  }
  return f;
}

// One flower 300 mm in front of TestCameraPose(), tilted by `tilt_deg` about the world Z axis,
// a backdrop of foliage behind it and plain light with no sensor effects.
inline World OneFlowerWorld(vision::Species species, double tilt_deg = 25.0) {
  World w;
  w.species = species;
  w.seed = 5;
  const double t = tilt_deg * M_PI / 180.0;
  w.flowers.push_back(TestFlower(species, Eigen::Vector3d(0, 0, 500),
                                 Eigen::Vector3d(std::sin(t), -std::cos(t), 0.0)));
  Backdrop b;
  b.centre_in_world = Eigen::Vector3d(0, 600, 500);
  b.normal_in_world = -Eigen::Vector3d::UnitY();
  b.up_in_world = Eigen::Vector3d::UnitZ();
  b.color = {0.05f, 0.12f, 0.03f};
  w.backdrop = b;
  w.ground.color = {0.1f, 0.065f, 0.04f};
  w.lighting.sun = {1.f, 1.f, 1.f};
  w.lighting.sky = {0.15f, 0.17f, 0.2f};
  w.lighting.direction_to_sun_in_world = Eigen::Vector3d(0.3, -0.6, 0.74).normalized();
  w.lighting.sky_zenith = {0.3f, 0.45f, 0.8f};
  w.lighting.sky_horizon = {0.7f, 0.75f, 0.8f};
  w.imaging.read_noise_dn = 0;
  w.imaging.shot_noise = 0;
  w.imaging.vignetting = 0;
  w.framing_camera_from_world = TestCameraPose();
  return w;
}

}  // namespace anthesis::robot::sim::testing
