// The simulated greenhouse world: plants (stems, leaves), flowers at known 3D poses, the
// ground, a backdrop, an optional chessboard target, and the light and imaging conditions of
// the scene. It is plain data: scene_generator.h fills it from a seed, renderer.h draws it.
//
// World frame: right-handed, Z up, the ground is the plane Z = 0, lengths in mm.
//
// Flower geometry convention (both species), along the flower's growth axis `axis_in_world`
// (a unit vector pointing the way the flower faces, out of the flower):
//   base (receptacle, bottom of the petal cup) --> pistil point A --> petal-ring centre B
//   B = A + ring_offset_mm * axis, ring_offset_mm > 0.
// The petal ring is the circle through the petal tips (radius petal_radius_mm) around B, in the
// plane normal to the axis. So in an image the arrow A -> B is the projected growth direction
// (paper C, section 3.2).
//   cantaloupe: A = centre of the stigma (the darker blob in the middle of the cup);
//   chrysanthemum: A = apex of the yellow stamen disc (where the suction nozzle touches).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"
#include "vision/species.h"

namespace anthesis::robot::sim {

// Linear-light colour or reflectance, each channel nominally in [0, 1].
struct Rgb {
  float r = 0.f;
  float g = 0.f;
  float b = 0.f;
};

struct Flower {
  int id = 0;  // 1..N, the label of this flower in instance masks
  vision::Species species = vision::Species::kCantaloupe;
  Eigen::Vector3d pistil_in_world = Eigen::Vector3d::Zero();  // point A, mm
  Eigen::Vector3d axis_in_world = Eigen::Vector3d::UnitZ();   // unit growth axis (A -> B)
  double petal_radius_mm = 15.0;  // radius of the petal-tip ring around the axis
  double ring_offset_mm = 4.0;    // A -> B distance along the axis (> 0)
  double pistil_height_mm = 2.0;  // base (cup bottom) -> A distance along the axis (>= 0)
  // Centre part: cantaloupe stigma sphere radius, or chrysanthemum stamen-disc radius (mm).
  double centre_radius_mm = 3.0;
  double centre_half_height_mm = 3.0;  // chrysanthemum disc dome half-height (cantaloupe: = radius)

  // Petals: `petal_layers` whorls of `petals_per_layer` petals (cantaloupe: 1 x 5).
  int petal_layers = 1;
  int petals_per_layer = 5;
  double petal_phase_rad = 0.0;     // angle of the first petal around the axis
  double petal_width_ratio = 0.55;  // petal half-width / petal_radius_mm at its widest
  double petal_notch = 0.3;         // how much shorter petals are between their tips (0..1)
  Rgb petal_color;                  // main petal colour (linear)
  Rgb centre_color;                 // stigma or stamen-disc colour (linear)
  uint64_t texture_seed = 0;        // seeds petal-length jitter, veins and speckle

  Eigen::Vector3d RingCentreInWorld() const {
    return pistil_in_world + ring_offset_mm * axis_in_world;
  }
  Eigen::Vector3d BaseInWorld() const { return pistil_in_world - pistil_height_mm * axis_in_world; }
};

enum class LeafShape {
  kPalmate,  // cantaloupe: broad, rounded, shallow lobes
  kLobed,    // chrysanthemum: narrower, deep pinnate lobes
};

// A flat leaf blade; its petiole is a Stem.
struct Leaf {
  Eigen::Vector3d base_in_world = Eigen::Vector3d::Zero();  // where the petiole meets the blade
  Eigen::Vector3d normal_in_world = Eigen::Vector3d::UnitZ();       // unit, front (upper) side
  Eigen::Vector3d tip_direction_in_world = Eigen::Vector3d::UnitX();  // unit, in the blade plane
  double length_mm = 100.0;  // base to tip
  double width_mm = 90.0;    // widest extent across the midrib
  LeafShape shape = LeafShape::kPalmate;
  int lobes = 5;           // lobes along the outline
  double lobe_depth = 0.15;  // 0 = smooth outline, 0.6 = deeply cut
  Rgb color;               // upper side (linear); the underside is paler
  uint64_t texture_seed = 0;
};

enum class StemKind {
  kPlant,      // green stems, petioles, pedicels, ovaries
  kStructure,  // greenhouse frame: beams and posts (grey, cast shadows)
};

// A capsule (cylinder with round ends) from `start` to `end`.
struct Stem {
  Eigen::Vector3d start_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_in_world = Eigen::Vector3d::UnitZ();
  double radius_mm = 3.0;
  StemKind kind = StemKind::kPlant;
  Rgb color;
};

enum class GroundKind {
  kSoil,         // brown soil with clods and weeds
  kMulch,        // black plastic mulch film with dust
  kLabFloor,     // plain grey floor (chessboard scenes)
};

struct Ground {
  GroundKind kind = GroundKind::kSoil;
  Rgb color;  // mean colour (linear)
  uint64_t texture_seed = 0;
};

enum class BackdropKind {
  kFoliage,     // the next plant row, far and out of focus
  kGreenhouse,  // film wall with posts, bright where the sky shows through
  kLabWall,     // plain wall (chessboard scenes)
};

// A vertical or slanted rectangle far behind the plants (the next row, a wall).
struct Backdrop {
  BackdropKind kind = BackdropKind::kFoliage;
  Eigen::Vector3d centre_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_in_world = -Eigen::Vector3d::UnitY();  // unit, the side it is seen from
  Eigen::Vector3d up_in_world = Eigen::Vector3d::UnitZ();       // unit, in the plane
  double half_width_mm = 3000.0;
  double half_height_mm = 2000.0;
  double brightness = 1.0;  // multiplies its reflectance (bright film in backlight)
  Rgb color;
  uint64_t texture_seed = 0;
};

// A printed chessboard on a flat board. Board frame (OpenCV's object-point convention): origin at
// the first inner corner, x along a row of inner corners, y along a column, z the board normal;
// inner corner (i, j) is at (i * square_mm, j * square_mm, 0). Printed on both faces.
struct ChessboardTarget {
  int inner_cols = 9;         // inner corners along x (OpenCV patternSize.width)
  int inner_rows = 6;         // inner corners along y (patternSize.height)
  double square_mm = 25.0;    // side of one square
  double margin_mm = 20.0;    // white border around the outer squares
  Rigid3 world_from_board;    // the board pose

  Status Validate() const;
  // Inner corners in the board frame, row by row: index j * inner_cols + i.
  std::vector<Eigen::Vector3d> CornersInBoard() const;
  std::vector<Eigen::Vector3d> CornersInWorld() const;
  Eigen::Vector3d CentreInBoard() const;  // centre of the printed area
};

enum class LightPreset {
  kVaried,     // one of the outdoor presets below, drawn from the seed, with random strength
  kDirect,     // sun behind or beside the camera, hard cast shadows
  kBacklight,  // low sun behind the plants, facing the camera; bright background, glare
  kOvercast,   // diffuse sky light, soft or no shadows
  kDappled,    // direct sun through the greenhouse frame: stripes of shadow
  kLab,        // indoor: soft even light (chessboard calibration scenes)
};
const char* LightPresetName(LightPreset preset);
Expected<LightPreset> ParseLightPreset(const std::string& name);

struct Lighting {
  LightPreset preset = LightPreset::kDirect;  // what produced these values (for the record)
  Eigen::Vector3d direction_to_sun_in_world = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  Rgb sun;                      // irradiance of a surface facing the sun, linear
  Rgb sky;                      // ambient light from above
  Rgb ground_bounce;            // ambient light from below
  double shadow_softness_mm = 2.0;  // penumbra width of cast shadows
  double translucency = 0.35;   // share of back light that petals and leaves let through
  Rgb sky_zenith;               // colour of the sky seen by rays that hit nothing
  Rgb sky_horizon;
};

// What the simulated sensor and lens do to the rendered radiance.
struct Imaging {
  double exposure = 1.0;          // linear gain before the tone curve
  double color_temperature_k = 5500.0;  // light colour; the camera's white balance is for 5500 K
  double read_noise_dn = 1.5;     // Gaussian read noise sigma, 8-bit digital numbers
  double shot_noise = 0.015;      // photon noise: sigma = shot_noise * sqrt(signal), signal in [0, 1]
  double lens_blur_px = 0.6;      // the lens's own blur (and the sensor's demosaicing): Gaussian sigma
  double focus_distance_mm = 300.0;  // depth (camera z) in sharp focus
  double defocus_px = 0.0;        // blur sigma in px of a point at twice the focus distance (0 = pinhole)
  double motion_blur_px = 0.0;    // length of a linear motion blur in px (0 = none)
  double motion_angle_deg = 0.0;  // its direction: image angle, atan2(dy, dx)
  double vignetting = 0.15;       // brightness loss at the image corners (0..1)
  double haze = 0.0;              // veiling glare: share of the mean brightness added everywhere
};

struct World {
  vision::Species species = vision::Species::kCantaloupe;
  uint64_t seed = 0;
  std::vector<Flower> flowers;  // ids 1..N in order
  std::vector<Leaf> leaves;
  std::vector<Stem> stems;
  Ground ground;
  std::optional<Backdrop> backdrop;
  std::optional<ChessboardTarget> chessboard;
  Lighting lighting;
  Imaging imaging;
  // The camera pose the scene was arranged for (flowers in its view, at the requested depths).
  Rigid3 framing_camera_from_world;

  const Flower* FindFlower(int id) const;
  Status Validate() const;  // finite poses, unit axes, positive sizes, ids 1..N
};

}  // namespace anthesis::robot::sim
