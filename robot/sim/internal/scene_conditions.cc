#include "robot/sim/internal/scene_conditions.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace anthesis::robot::sim::internal {
namespace {

constexpr double kDeg = M_PI / 180.0;

Rgb Scale(const Rgb& c, double s) {
  return {static_cast<float>(c.r * s), static_cast<float>(c.g * s), static_cast<float>(c.b * s)};
}

Eigen::Vector3d SunDirection(const Eigen::Vector3d& horizontal, double azimuth_offset_deg,
                             double elevation_deg) {
  const Eigen::Vector3d h =
      Eigen::AngleAxisd(azimuth_offset_deg * kDeg, Eigen::Vector3d::UnitZ()) * horizontal;
  const double e = elevation_deg * kDeg;
  return (h * std::cos(e) + Eigen::Vector3d::UnitZ() * std::sin(e)).normalized();
}

}  // namespace

Rgb HsvToLinear(double hue_deg, double saturation, double value) {
  const double h = std::fmod(std::fmod(hue_deg, 360.0) + 360.0, 360.0) / 60.0;
  const double c = value * saturation;
  const double x = c * (1.0 - std::abs(std::fmod(h, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (h < 1) {
    r = c, g = x;
  } else if (h < 2) {
    r = x, g = c;
  } else if (h < 3) {
    g = c, b = x;
  } else if (h < 4) {
    g = x, b = c;
  } else if (h < 5) {
    r = x, b = c;
  } else {
    r = c, b = x;
  }
  const double m = value - c;
  auto lin = [](double v) { return static_cast<float>(std::pow(std::clamp(v, 0.0, 1.0), 2.2)); };
  return {lin(r + m), lin(g + m), lin(b + m)};
}

Eigen::Vector3d Perpendicular(const Eigen::Vector3d& v) {
  const Eigen::Vector3d helper =
      std::abs(v.x()) < 0.8 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return helper.cross(v).normalized();
}

Eigen::Vector3d TiltedDirection(const Eigen::Vector3d& around, double tilt_rad,
                                double azimuth_rad) {
  const Eigen::Vector3d a = around.normalized();
  const Eigen::Vector3d e1 = Perpendicular(a);
  const Eigen::Vector3d e2 = a.cross(e1);
  return (a * std::cos(tilt_rad) +
          (e1 * std::cos(azimuth_rad) + e2 * std::sin(azimuth_rad)) * std::sin(tilt_rad))
      .normalized();
}

Lighting DrawLighting(LightPreset preset, const Eigen::Vector3d& view_horizontal, SceneRng& rng) {
  if (preset == LightPreset::kVaried) {
    const double pick = rng.Unit();
    preset = pick < 0.35   ? LightPreset::kDirect
             : pick < 0.55 ? LightPreset::kBacklight
             : pick < 0.8  ? LightPreset::kOvercast
                           : LightPreset::kDappled;
  }
  Lighting l;
  l.preset = preset;
  const Rgb sky_blue{0.13f, 0.16f, 0.22f};
  l.sky_zenith = {0.32f, 0.48f, 0.8f};
  l.sky_horizon = {0.75f, 0.8f, 0.86f};
  l.ground_bounce = {0.05f, 0.05f, 0.04f};
  switch (preset) {
    case LightPreset::kDirect:
    case LightPreset::kDappled:
      l.direction_to_sun_in_world =
          SunDirection(-view_horizontal, rng.Uniform(-70, 70), rng.Uniform(30, 70));
      l.sun = Scale(Rgb{1.f, 0.97f, 0.92f}, rng.Uniform(0.9, 1.3));
      l.sky = Scale(sky_blue, rng.Uniform(0.8, 1.4));
      l.shadow_softness_mm = rng.Uniform(1.5, 4.0);
      l.translucency = rng.Uniform(0.3, 0.45);
      break;
    case LightPreset::kBacklight:
      l.direction_to_sun_in_world =
          SunDirection(view_horizontal, rng.Uniform(-40, 40), rng.Uniform(10, 35));
      l.sun = Scale(Rgb{1.f, 0.93f, 0.82f}, rng.Uniform(1.0, 1.5));
      l.sky = Scale(sky_blue, rng.Uniform(1.1, 1.8));
      l.ground_bounce = {0.07f, 0.07f, 0.05f};
      l.shadow_softness_mm = rng.Uniform(2.0, 5.0);
      l.translucency = rng.Uniform(0.45, 0.6);
      l.sky_horizon = {1.2f, 1.15f, 1.05f};
      break;
    case LightPreset::kOvercast:
      l.direction_to_sun_in_world =
          SunDirection(view_horizontal, rng.Uniform(-180, 180), rng.Uniform(50, 85));
      l.sun = Scale(Rgb{1.f, 1.f, 1.f}, rng.Uniform(0.08, 0.25));
      l.sky = Scale(Rgb{0.5f, 0.52f, 0.56f}, rng.Uniform(0.8, 1.25));
      l.ground_bounce = {0.1f, 0.1f, 0.09f};
      l.shadow_softness_mm = 8.0;
      l.translucency = 0.35;
      l.sky_zenith = {0.7f, 0.72f, 0.76f};
      l.sky_horizon = {0.85f, 0.86f, 0.88f};
      break;
    case LightPreset::kLab:
    case LightPreset::kVaried:
      l.direction_to_sun_in_world =
          SunDirection(-view_horizontal, rng.Uniform(-30, 30), rng.Uniform(25, 50));
      l.sun = Scale(Rgb{1.f, 0.98f, 0.95f}, rng.Uniform(0.3, 0.45));
      l.sky = Scale(Rgb{0.45f, 0.45f, 0.44f}, rng.Uniform(0.9, 1.1));
      l.ground_bounce = {0.2f, 0.2f, 0.19f};
      l.shadow_softness_mm = 6.0;
      l.translucency = 0.3;
      l.sky_zenith = {0.6f, 0.6f, 0.6f};
      l.sky_horizon = {0.6f, 0.6f, 0.6f};
      break;
  }
  return l;
}

Imaging DrawImaging(LightPreset preset, const ImagingDraw& draw, SceneRng& rng) {
  Imaging m;
  switch (preset) {
    case LightPreset::kDirect:
    case LightPreset::kDappled:
      m.exposure = rng.Uniform(0.7, 1.15);
      m.color_temperature_k = rng.Uniform(4800, 6500);
      break;
    case LightPreset::kBacklight:
      m.exposure = rng.Uniform(0.75, 1.25);
      m.color_temperature_k = rng.Uniform(3800, 5500);
      break;
    case LightPreset::kOvercast:
      m.exposure = rng.Uniform(0.85, 1.4);
      m.color_temperature_k = rng.Uniform(6000, 7500);
      break;
    case LightPreset::kLab:
    case LightPreset::kVaried:
      m.exposure = rng.Uniform(0.9, 1.15);
      m.color_temperature_k = rng.Uniform(4000, 5500);
      break;
  }
  // Every value is drawn whatever the switches say, so turning noise or blur off leaves the
  // rest of the scene (drawn after this) unchanged.
  const double read_noise = rng.Uniform(0.8, 3.0);
  const double shot_noise = rng.Uniform(0.006, 0.025);
  m.read_noise_dn = draw.sensor_noise ? read_noise : 0.0;
  m.shot_noise = draw.sensor_noise ? shot_noise : 0.0;
  m.focus_distance_mm = rng.Uniform(draw.focus_min_mm, draw.focus_max_mm);
  const double defocus = rng.Uniform(0.0, draw.max_defocus_px);
  const bool strong = rng.Chance(0.6);
  m.defocus_px = draw.blur ? (strong ? defocus : 0.2 * defocus) : 0.0;
  const bool moving = rng.Chance(0.25);
  const double motion = rng.Uniform(1.0, std::max(1.0, draw.max_motion_blur_px));
  m.motion_blur_px = draw.blur && moving && draw.max_motion_blur_px >= 1.0 ? motion : 0.0;
  m.motion_angle_deg = rng.Uniform(-180.0, 180.0);
  m.vignetting = rng.Uniform(0.05, 0.3);
  m.lens_blur_px = rng.Uniform(0.4, 0.8);
  m.haze = preset == LightPreset::kBacklight ? rng.Uniform(0.04, 0.15) : rng.Uniform(0.0, 0.03);
  return m;
}

}  // namespace anthesis::robot::sim::internal
