// Light and sensor conditions drawn for a scene, and colour helpers shared by the scene builders.
#pragma once

#include <Eigen/Core>

#include "robot/sim/internal/sim_math.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim::internal {

// HSV (hue in degrees, saturation and value in [0, 1], as a person picks colours on screen)
// to linear-light reflectance.
Rgb HsvToLinear(double hue_deg, double saturation, double value);

// Sun, sky and bounce light for `preset` (kVaried picks one outdoor preset). `view_horizontal`
// is the framing camera's viewing direction projected on the ground plane (unit): direct light
// comes from behind the camera, back light from behind the plants.
Lighting DrawLighting(LightPreset preset, const Eigen::Vector3d& view_horizontal, SceneRng& rng);

struct ImagingDraw {
  bool sensor_noise = true;
  bool blur = true;
  double max_defocus_px = 1.2;
  double max_motion_blur_px = 3.0;
  double focus_min_mm = 200.0;  // focus distance range
  double focus_max_mm = 370.0;
};
Imaging DrawImaging(LightPreset preset, const ImagingDraw& draw, SceneRng& rng);

// A vector perpendicular to unit `v`.
Eigen::Vector3d Perpendicular(const Eigen::Vector3d& v);
// `around` tilted by `tilt_rad` towards the azimuth `azimuth_rad` (unit result).
Eigen::Vector3d TiltedDirection(const Eigen::Vector3d& around, double tilt_rad, double azimuth_rad);

}  // namespace anthesis::robot::sim::internal
