#include "gui/app/rig_geometry.h"

#include <algorithm>
#include <cmath>

namespace anthesis::gui {

namespace {

constexpr double kBeam = 40.0;  // beam cross-section, mm

const robot::ControllerProfile* GantryController(const robot::RigProfile& profile) {
  for (const auto& c : profile.controllers) {
    if (c.role == robot::ControllerRole::kGantry) return &c;
  }
  return nullptr;
}

// Carriage travel box per world axis (an undeclared axis has [0, 0]).
void TravelBox(const robot::RigProfile& profile, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  *lo = Eigen::Vector3d::Zero();
  *hi = Eigen::Vector3d::Zero();
  if (const auto* gantry = GantryController(profile)) {
    for (const auto& axis : gantry->axes) {
      const int index = axis.letter == 'X' ? 0 : axis.letter == 'Y' ? 1 : axis.letter == 'Z' ? 2 : -1;
      if (index < 0 || axis.units != robot::AxisUnits::kMillimetres) continue;
      (*lo)[index] = axis.min;
      (*hi)[index] = axis.max;
    }
  }
}

bool HasAxis(const robot::RigProfile& profile, char letter) {
  const auto* gantry = GantryController(profile);
  return gantry != nullptr && gantry->FindAxis(letter) != nullptr;
}

SceneBox Box(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const char* role) {
  return SceneBox{a.cwiseMin(b), a.cwiseMax(b), role};
}

// Points carried by the carriage, in the carriage frame: mounted cameras, the arm base, the
// picking head's tool point.
std::vector<Eigen::Vector3d> CarriedPoints(const robot::RigProfile& profile) {
  std::vector<Eigen::Vector3d> points = {Eigen::Vector3d::Zero()};
  for (const auto& camera : profile.cameras) {
    if (camera.mount == robot::CameraMount::kCarriage) points.push_back(camera.camera_from_mount.Inverse().translation);
  }
  if (profile.arm) points.push_back(profile.arm->carriage_from_base.translation);
  if (profile.end_effector) points.push_back(profile.end_effector->carriage_from_tool.translation);
  return points;
}

double ArmReach(const robot::ArmMount& mount) {
  double reach = mount.arm.flange_from_tool.translation.norm();
  for (const auto& joint : mount.arm.joints) reach += std::abs(joint.a_mm) + std::abs(joint.d_mm);
  return reach;
}

void Grow(Eigen::Vector3d& lo, Eigen::Vector3d& hi, const Eigen::Vector3d& p) {
  lo = lo.cwiseMin(p);
  hi = hi.cwiseMax(p);
}

}  // namespace

AxisPositions HomePositions(const robot::RigProfile& profile) {
  AxisPositions home;
  if (const auto* gantry = GantryController(profile)) {
    for (const auto& axis : gantry->axes) home[axis.letter] = axis.HomePosition(gantry->homing.pulloff);
  }
  return home;
}

Rigid3 GantryFromCarriage(const AxisPositions& position) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const auto& [letter, value] : position) {
    if (letter == 'X') t.x() = value;
    if (letter == 'Y') t.y() = value;
    if (letter == 'Z') t.z() = value;
  }
  return Rigid3(Eigen::Quaterniond::Identity(), t);
}

Rigid3 GantryFromCamera(const robot::CameraProfile& camera, const AxisPositions& position) {
  const Rigid3 mount_from_camera = camera.camera_from_mount.Inverse();
  if (camera.mount == robot::CameraMount::kGantry) return mount_from_camera;
  return GantryFromCarriage(position) * mount_from_camera;
}

calibration::CameraModel ProfileCameraModel(const robot::CameraProfile& camera) {
  if (camera.intrinsics) return *camera.intrinsics;
  const double f = 0.5 * camera.width / std::tan(30.0 * M_PI / 180.0);
  return calibration::CameraModel::Ideal(camera.width, camera.height, f, 0.5 * (camera.width - 1),
                                         0.5 * (camera.height - 1));
}

void BuildRigStructure(const robot::RigProfile& profile, SceneContent& scene) {
  scene.structure_revision++;
  scene.rig_name = profile.name;
  scene.frame.clear();
  Eigen::Vector3d lo, hi;
  TravelBox(profile, &lo, &hi);
  // Degenerate (undeclared) axes still get a visible box.
  Eigen::Vector3d limits_lo = lo, limits_hi = hi;
  for (int i = 0; i < 3; ++i) {
    if (limits_hi[i] - limits_lo[i] < 1.0) {
      limits_lo[i] -= 5.0;
      limits_hi[i] += 5.0;
    }
  }
  scene.soft_limits = SceneBox{limits_lo, limits_hi, "soft_limits"};

  // The carried parts swept over the travel give the footprint of the machine.
  Eigen::Vector3d sweep_lo = lo, sweep_hi = hi;
  for (const auto& p : CarriedPoints(profile)) {
    Grow(sweep_lo, sweep_hi, lo + p);
    Grow(sweep_lo, sweep_hi, hi + p);
  }
  for (const auto& camera : profile.cameras) {
    if (camera.mount == robot::CameraMount::kGantry) Grow(sweep_lo, sweep_hi, camera.camera_from_mount.Inverse().translation);
  }

  const bool cartesian = HasAxis(profile, 'Y') && HasAxis(profile, 'Z');
  double floor_z = 0.0;
  if (cartesian) {
    // Posts at the corners of the XY travel, rails along X on top, above the carriage's travel.
    const double x0 = lo.x() - 120.0, x1 = hi.x() + 120.0;
    const double y0 = lo.y() - 120.0, y1 = hi.y() + 120.0;
    const double top = hi.z() + 80.0;
    floor_z = std::min(sweep_lo.z(), lo.z()) - 300.0;
    for (double x : {x0, x1}) {
      for (double y : {y0, y1}) {
        scene.frame.push_back(Box({x - kBeam / 2, y - kBeam / 2, floor_z}, {x + kBeam / 2, y + kBeam / 2, top}, "frame"));
      }
    }
    for (double y : {y0, y1}) {
      scene.frame.push_back(Box({x0, y - kBeam / 2, top - kBeam}, {x1, y + kBeam / 2, top}, "frame"));
    }
  } else {
    // A carriage on two floor rails along X, either side of what it carries.
    const double x0 = lo.x() - 300.0, x1 = hi.x() + 300.0;
    floor_z = -kBeam;
    for (double y : {sweep_lo.y() - 80.0, sweep_hi.y() + 80.0}) {
      scene.frame.push_back(Box({x0, y - kBeam / 2, floor_z}, {x1, y + kBeam / 2, 0.0}, "frame"));
    }
  }

  // The tool's workspace: the carriage travel widened by the arm's reach, or the tool point's
  // travel for a picking head.
  scene.has_workspace = false;
  if (profile.arm) {
    const double reach = ArmReach(*profile.arm);
    const Eigen::Vector3d base = profile.arm->carriage_from_base.translation;
    Eigen::Vector3d w_lo = lo + base - Eigen::Vector3d::Constant(reach);
    Eigen::Vector3d w_hi = hi + base + Eigen::Vector3d::Constant(reach);
    w_lo.z() = std::max(w_lo.z(), floor_z);
    scene.workspace = SceneBox{w_lo, w_hi, "workspace"};
    scene.has_workspace = true;
  } else if (profile.end_effector) {
    const Eigen::Vector3d tool = profile.end_effector->carriage_from_tool.translation;
    scene.workspace = SceneBox{limits_lo + tool, limits_hi + tool, "workspace"};
    scene.has_workspace = true;
  }

  scene.floor_centre = Eigen::Vector3d(0.5 * (sweep_lo.x() + sweep_hi.x()), 0.5 * (sweep_lo.y() + sweep_hi.y()), floor_z);
  scene.floor_half_extent_mm =
      0.5 * std::max(sweep_hi.x() - sweep_lo.x(), sweep_hi.y() - sweep_lo.y()) + 400.0;

  Eigen::Vector3d b_lo = sweep_lo, b_hi = sweep_hi;
  for (const auto& box : scene.frame) {
    Grow(b_lo, b_hi, box.min);
    Grow(b_lo, b_hi, box.max);
  }
  Grow(b_lo, b_hi, Eigen::Vector3d(b_lo.x(), b_lo.y(), floor_z));
  scene.bounds_min = b_lo;
  scene.bounds_max = b_hi;
}

void UpdateRigPose(const robot::RigProfile& profile,
                   const AxisPositions& position,
                   const std::optional<std::vector<Eigen::Vector3d>>& arm_points_in_carriage,
                   SceneContent& scene) {
  scene.pose_revision++;
  scene.moving.clear();
  scene.frustums.clear();
  const Rigid3 gantry_from_carriage = GantryFromCarriage(position);
  const Eigen::Vector3d c = gantry_from_carriage.translation;
  Eigen::Vector3d lo, hi;
  TravelBox(profile, &lo, &hi);
  const bool cartesian = HasAxis(profile, 'Y') && HasAxis(profile, 'Z');

  if (cartesian) {
    const double y0 = lo.y() - 120.0, y1 = hi.y() + 120.0;
    const double top = hi.z() + 80.0;
    scene.moving.push_back(Box({c.x() - 30, y0, top - 2 * kBeam}, {c.x() + 30, y1, top - kBeam}, "bridge"));
    scene.moving.push_back(Box({c.x() - 60, c.y() - 60, top - 2 * kBeam - 50}, {c.x() + 60, c.y() + 60, top - 2 * kBeam},
                               "carriage"));
    Eigen::Vector3d tool = c;
    if (profile.end_effector) tool = gantry_from_carriage * profile.end_effector->carriage_from_tool.translation;
    scene.moving.push_back(Box({c.x() - 20, c.y() - 20, tool.z()}, {c.x() + 20, c.y() + 20, top - 2 * kBeam - 50}, "slide"));
    scene.tool_position = tool;
    scene.tool_axis = -Eigen::Vector3d::UnitZ();
  } else {
    Eigen::Vector3d s_lo = Eigen::Vector3d::Zero(), s_hi = Eigen::Vector3d::Zero();
    for (const auto& p : CarriedPoints(profile)) Grow(s_lo, s_hi, p);
    scene.moving.push_back(Box({c.x() - 220, s_lo.y() - 60, 0.0}, {c.x() + 220, s_hi.y() + 60, 35.0}, "carriage"));
    for (const auto& camera : profile.cameras) {
      if (camera.mount != robot::CameraMount::kCarriage) continue;
      const Eigen::Vector3d p = gantry_from_carriage * camera.camera_from_mount.Inverse().translation;
      scene.moving.push_back(Box({p.x() - 15, p.y() - 15, 35.0}, {p.x() + 15, p.y() + 15, p.z() - 20}, "mount"));
      scene.moving.push_back(Box(p - Eigen::Vector3d(35, 20, 20), p + Eigen::Vector3d(35, 20, 20), "camera_body"));
    }
    if (profile.arm) {
      const Eigen::Vector3d base = gantry_from_carriage * profile.arm->carriage_from_base.translation;
      scene.moving.push_back(Box({base.x() - 60, base.y() - 60, 35.0}, {base.x() + 60, base.y() + 60, base.z()}, "arm_pedestal"));
    }
  }

  scene.has_arm = false;
  scene.arm_joints.clear();
  if (arm_points_in_carriage && !arm_points_in_carriage->empty()) {
    for (const auto& p : *arm_points_in_carriage) scene.arm_joints.push_back(gantry_from_carriage * p);
    scene.has_arm = true;
    scene.tool_position = scene.arm_joints.back();
    if (scene.arm_joints.size() >= 2) {
      scene.tool_axis = (scene.arm_joints.back() - scene.arm_joints[scene.arm_joints.size() - 2]).normalized();
    }
  }

  for (const auto& camera : profile.cameras) {
    const Rigid3 gantry_from_camera = GantryFromCamera(camera, position);
    const calibration::CameraModel model = ProfileCameraModel(camera);
    SceneFrustum f;
    f.name = camera.name;
    f.apex = gantry_from_camera.translation;
    const Eigen::Vector2d corners[4] = {{-0.5, -0.5},
                                        {model.width - 0.5, -0.5},
                                        {model.width - 0.5, model.height - 0.5},
                                        {-0.5, model.height - 0.5}};
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector3d ray = model.PixelRay(corners[i]);
      if (!ray.allFinite()) ray = Eigen::Vector3d::UnitZ();
      f.corner_rays[i] = gantry_from_camera.rotation * ray;
    }
    f.optical_axis = gantry_from_camera.rotation * Eigen::Vector3d::UnitZ();
    f.image_up = gantry_from_camera.rotation * -Eigen::Vector3d::UnitY();
    f.horizontal_fov_deg = 2.0 * std::atan(0.5 * model.width / model.fx) * 180.0 / M_PI;
    f.vertical_fov_deg = 2.0 * std::atan(0.5 * model.height / model.fy) * 180.0 / M_PI;
    f.depth_mm = 350.0;
    scene.frustums.push_back(f);
  }
}

}  // namespace anthesis::gui
