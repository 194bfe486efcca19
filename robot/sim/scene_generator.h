// Scene generation: a reproducible greenhouse world from a seed and options. Flowers are placed
// in the view of a framing camera at requested depths and tilts, with leaves in front of some of
// them, overlapping neighbours, stems, a ground and a backdrop, and randomised light and sensor
// conditions. The same options and seed always give the same world (and so the same images).
#pragma once

#include <cstdint>
#include <optional>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"
#include "robot/sim/world.h"
#include "vision/species.h"

namespace anthesis::robot::sim {

struct SceneOptions {
  vision::Species species = vision::Species::kCantaloupe;
  // Camera the scene is arranged for; its view holds the flowers. Paper C's 640x480 by default.
  calibration::CameraModel camera = calibration::CameraModel::PaperC();
  // Pose of that camera; unset = DefaultFramingPose(species).
  std::optional<Rigid3> framing_camera_from_world;

  int min_flowers = 2;  // flowers per scene, drawn uniformly in [min, max]
  int max_flowers = 6;
  double depth_min_mm = 200.0;  // pistil depth (camera z) range in the framing camera
  double depth_max_mm = 370.0;
  double tilt_min_deg = 10.0;   // angle between growth axis and the direction to the camera
  double tilt_max_deg = 55.0;
  double petal_radius_min_mm = 11.0;  // petal-ring radius range
  double petal_radius_max_mm = 18.0;
  // Pistils stay at least this far inside the image (px), so every flower is mostly in view.
  double image_margin_px = 40.0;
  double occluded_share = 0.3;   // share of flowers that get a leaf partly in front of them
  double overlap_share = 0.25;   // share of flowers placed to overlap another flower in the image
  int min_leaves = 18;           // background and surrounding leaves
  int max_leaves = 32;

  LightPreset light = LightPreset::kVaried;
  bool sensor_noise = true;  // draw read and shot noise levels (else none)
  bool blur = true;          // draw defocus and, in some scenes, motion blur (else sharp)
  double max_defocus_px = 1.2;      // upper end of the defocus drawn per scene
  double max_motion_blur_px = 3.0;  // upper end of the motion blur (drawn in ~1/4 of scenes)

  // Species defaults: cantaloupe (paper C: 200-370 mm, 2-6 flowers, large leaves, camera looking
  // sideways at the plant wall) or chrysanthemum (paper H: 150-600 mm, 6-16 flowers, small
  // lobed leaves, camera looking down at the bed).
  static SceneOptions ForSpecies(vision::Species species);

  Status Validate() const;
};

// Where the framing camera sits by default (world frame, Z up, ground at Z = 0):
//   cantaloupe: at (0, 0, 900) looking horizontally along +Y at the trellised plant wall;
//   chrysanthemum: at (0, 0, 750) looking straight down, image up = +Y.
Rigid3 DefaultFramingPose(vision::Species species);

// Generates the world for `seed`. Fails only on invalid options.
Expected<World> GenerateWorld(const SceneOptions& options, uint64_t seed);

}  // namespace anthesis::robot::sim
