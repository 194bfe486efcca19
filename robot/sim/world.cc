#include "robot/sim/world.h"

#include <cmath>
#include <string>

namespace anthesis::robot::sim {
namespace {

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }
bool Unit(const Eigen::Vector3d& v) { return v.allFinite() && std::abs(v.norm() - 1.0) < 1e-6; }
bool FiniteColor(const Rgb& c) {
  return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b) && c.r >= 0 && c.g >= 0 &&
         c.b >= 0;
}
bool PositiveFinite(double v) { return std::isfinite(v) && v > 0; }

Error Invalid(const std::string& what) { return MakeError(ErrorCode::kInvalidArgument, what); }

}  // namespace

const char* LightPresetName(LightPreset preset) {
  switch (preset) {
    case LightPreset::kVaried: return "varied";
    case LightPreset::kDirect: return "direct";
    case LightPreset::kBacklight: return "backlight";
    case LightPreset::kOvercast: return "overcast";
    case LightPreset::kDappled: return "dappled";
    case LightPreset::kLab: return "lab";
  }
  return "unknown";
}

Expected<LightPreset> ParseLightPreset(const std::string& name) {
  for (LightPreset p : {LightPreset::kVaried, LightPreset::kDirect, LightPreset::kBacklight,
                        LightPreset::kOvercast, LightPreset::kDappled, LightPreset::kLab}) {
    if (name == LightPresetName(p)) return p;
  }
  return Invalid("unknown light preset '" + name +
                 "' (use varied, direct, backlight, overcast, dappled or lab)");
}

Status ChessboardTarget::Validate() const {
  if (inner_cols < 2 || inner_rows < 2 || inner_cols > 100 || inner_rows > 100) {
    return Invalid("chessboard needs 2..100 inner corners per side, got " +
                   std::to_string(inner_cols) + "x" + std::to_string(inner_rows));
  }
  if (!PositiveFinite(square_mm)) return Invalid("chessboard square size must be positive");
  if (!std::isfinite(margin_mm) || margin_mm < 0) {
    return Invalid("chessboard margin must be >= 0");
  }
  if (!Finite(world_from_board.translation) || !world_from_board.rotation.coeffs().allFinite()) {
    return Invalid("chessboard pose must be finite");
  }
  return Status::Ok();
}

std::vector<Eigen::Vector3d> ChessboardTarget::CornersInBoard() const {
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(static_cast<size_t>(inner_cols * inner_rows));
  for (int j = 0; j < inner_rows; ++j) {
    for (int i = 0; i < inner_cols; ++i) corners.emplace_back(i * square_mm, j * square_mm, 0.0);
  }
  return corners;
}

std::vector<Eigen::Vector3d> ChessboardTarget::CornersInWorld() const {
  std::vector<Eigen::Vector3d> corners = CornersInBoard();
  for (auto& c : corners) c = world_from_board * c;
  return corners;
}

Eigen::Vector3d ChessboardTarget::CentreInBoard() const {
  return {0.5 * (inner_cols - 1) * square_mm, 0.5 * (inner_rows - 1) * square_mm, 0.0};
}

const Flower* World::FindFlower(int id) const {
  for (const Flower& f : flowers) {
    if (f.id == id) return &f;
  }
  return nullptr;
}

Status World::Validate() const {
  if (flowers.size() > 60000) return Invalid("world has too many flowers for a 16-bit mask");
  for (size_t i = 0; i < flowers.size(); ++i) {
    const Flower& f = flowers[i];
    const std::string name = "flower " + std::to_string(i + 1);
    if (f.id != static_cast<int>(i) + 1) return Invalid(name + " must have id " + std::to_string(i + 1));
    if (!Finite(f.pistil_in_world)) return Invalid(name + " has a non-finite position");
    if (!Unit(f.axis_in_world)) return Invalid(name + " growth axis must be a unit vector");
    if (!PositiveFinite(f.petal_radius_mm) || !PositiveFinite(f.ring_offset_mm) ||
        !PositiveFinite(f.centre_radius_mm) || !PositiveFinite(f.centre_half_height_mm) ||
        !std::isfinite(f.pistil_height_mm) || f.pistil_height_mm < 0) {
      return Invalid(name + " sizes must be positive and finite");
    }
    if (f.petal_layers < 1 || f.petal_layers > 3 || f.petals_per_layer < 3 ||
        f.petals_per_layer > 200) {
      return Invalid(name + " needs 1-3 petal layers of 3-200 petals");
    }
    if (!std::isfinite(f.petal_width_ratio) || f.petal_width_ratio <= 0 ||
        !std::isfinite(f.petal_notch) || f.petal_notch < 0 || f.petal_notch > 1 ||
        !std::isfinite(f.petal_phase_rad)) {
      return Invalid(name + " petal shape parameters are out of range");
    }
    if (!FiniteColor(f.petal_color) || !FiniteColor(f.centre_color)) {
      return Invalid(name + " colours must be finite and non-negative");
    }
  }
  for (size_t i = 0; i < leaves.size(); ++i) {
    const Leaf& l = leaves[i];
    const std::string name = "leaf " + std::to_string(i);
    if (!Finite(l.base_in_world) || !Unit(l.normal_in_world) || !Unit(l.tip_direction_in_world)) {
      return Invalid(name + " needs a finite base and unit normal and tip direction");
    }
    if (std::abs(l.normal_in_world.dot(l.tip_direction_in_world)) > 0.999) {
      return Invalid(name + " tip direction must not be parallel to its normal");
    }
    if (!PositiveFinite(l.length_mm) || !PositiveFinite(l.width_mm) || l.lobes < 0 ||
        !std::isfinite(l.lobe_depth) || l.lobe_depth < 0 || l.lobe_depth > 0.9 ||
        !FiniteColor(l.color)) {
      return Invalid(name + " size, lobes or colour out of range");
    }
  }
  for (size_t i = 0; i < stems.size(); ++i) {
    const Stem& s = stems[i];
    if (!Finite(s.start_in_world) || !Finite(s.end_in_world) || !PositiveFinite(s.radius_mm) ||
        !FiniteColor(s.color)) {
      return Invalid("stem " + std::to_string(i) + " needs finite ends, a positive radius and a colour");
    }
  }
  if (backdrop) {
    const Backdrop& b = *backdrop;
    if (!Finite(b.centre_in_world) || !Unit(b.normal_in_world) || !Unit(b.up_in_world) ||
        std::abs(b.normal_in_world.dot(b.up_in_world)) > 0.999 ||
        !PositiveFinite(b.half_width_mm) || !PositiveFinite(b.half_height_mm) ||
        !std::isfinite(b.brightness) || b.brightness < 0 || !FiniteColor(b.color)) {
      return Invalid("backdrop needs a finite centre, unit normal and up, positive size");
    }
  }
  if (chessboard) ANTHESIS_RETURN_IF_ERROR(chessboard->Validate());
  const Lighting& l = lighting;
  if (!Unit(l.direction_to_sun_in_world) || !FiniteColor(l.sun) || !FiniteColor(l.sky) ||
      !FiniteColor(l.ground_bounce) || !FiniteColor(l.sky_zenith) || !FiniteColor(l.sky_horizon) ||
      !std::isfinite(l.shadow_softness_mm) || l.shadow_softness_mm < 0 ||
      !std::isfinite(l.translucency) || l.translucency < 0 || l.translucency > 1) {
    return Invalid("lighting needs a unit sun direction and finite, non-negative light levels");
  }
  const Imaging& m = imaging;
  if (!PositiveFinite(m.exposure) || !PositiveFinite(m.color_temperature_k) ||
      !std::isfinite(m.read_noise_dn) || m.read_noise_dn < 0 || !std::isfinite(m.shot_noise) ||
      m.shot_noise < 0 || !PositiveFinite(m.focus_distance_mm) || !std::isfinite(m.lens_blur_px) ||
      m.lens_blur_px < 0 || m.lens_blur_px > 10 || !std::isfinite(m.defocus_px) ||
      m.defocus_px < 0 || m.defocus_px > 20 || !std::isfinite(m.motion_blur_px) ||
      m.motion_blur_px < 0 || m.motion_blur_px > 50 || !std::isfinite(m.motion_angle_deg) ||
      !std::isfinite(m.vignetting) || m.vignetting < 0 || m.vignetting > 1 ||
      !std::isfinite(m.haze) || m.haze < 0 || m.haze > 1) {
    return Invalid("imaging parameters out of range (exposure, noise, blur, vignetting, haze)");
  }
  if (!Finite(framing_camera_from_world.translation) ||
      !framing_camera_from_world.rotation.coeffs().allFinite()) {
    return Invalid("framing camera pose must be finite");
  }
  return Status::Ok();
}

}  // namespace anthesis::robot::sim
