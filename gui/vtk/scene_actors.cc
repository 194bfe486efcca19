#include "gui/vtk/scene_actors.h"

#include <cmath>

#include <vtkActor.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>

#include "gui/vtk/vtk_shapes.h"

namespace anthesis::gui {

namespace {

const Rgb kFrame = {0.52, 0.56, 0.62};
const Rgb kCarriage = {0.28, 0.52, 0.82};
const Rgb kSoftLimits = {1.00, 0.62, 0.12};
const Rgb kWorkspace = {0.30, 0.80, 0.90};
const Rgb kArm = {0.80, 0.82, 0.86};
const Rgb kJoint = {0.25, 0.28, 0.32};
const Rgb kTool = {0.95, 0.45, 0.85};
const Rgb kFrustum = {1.00, 0.90, 0.30};
const Rgb kReachable = {0.25, 0.90, 0.35};
const Rgb kUnreachable = {0.95, 0.25, 0.25};
const Rgb kChecking = {0.62, 0.64, 0.68};
const Rgb kSelected = {1.00, 0.85, 0.15};
const Rgb kPath = {0.95, 0.35, 0.95};
const Rgb kGrid = {0.45, 0.50, 0.55};

}  // namespace

SceneActors::SceneActors(vtkRenderer* renderer) : renderer_(renderer) {}

void SceneActors::Replace(const std::string& name, Layer actors) {
  for (auto& actor : layers_[name]) renderer_->RemoveActor(actor);
  layers_[name] = std::move(actors);
  const bool visible = visible_.count(name) ? visible_[name] : true;
  for (auto& actor : layers_[name]) {
    actor->SetVisibility(visible);
    renderer_->AddActor(actor);
  }
}

void SceneActors::SetVisible(const std::string& name, bool visible) {
  visible_[name] = visible;
  for (auto& actor : layers_[name]) actor->SetVisibility(visible);
}

void SceneActors::Sync(const AppState& state) {
  const SceneContent& scene = state.scene;
  if (scene.structure_revision != structure_revision_) {
    structure_revision_ = scene.structure_revision;
    Layer grid;
    const double spacing = scene.floor_half_extent_mm > 1500.0 ? 200.0 : 100.0;
    grid.push_back(MakeGrid(scene.floor_centre.head<2>(), scene.floor_half_extent_mm, spacing,
                            scene.floor_centre.z(), kGrid));
    for (auto& axis : MakeAxes(Eigen::Isometry3d::Identity(), 150.0)) grid.push_back(axis);
    Replace("grid", std::move(grid));

    Layer frame;
    for (const auto& box : scene.frame) frame.push_back(MakeSolidBox(box.min, box.max, kFrame));
    Replace("frame", std::move(frame));

    Layer limits;
    limits.push_back(MakeBoxOutline(scene.soft_limits.min, scene.soft_limits.max, kSoftLimits, 2.0));
    if (scene.has_workspace) limits.push_back(MakeBoxOutline(scene.workspace.min, scene.workspace.max, kWorkspace, 1.0));
    Replace("limits", std::move(limits));
  }

  if (scene.pose_revision != pose_revision_) {
    pose_revision_ = scene.pose_revision;
    Layer moving;
    for (const auto& box : scene.moving) {
      const Rgb colour = box.role == "carriage" || box.role == "bridge" ? kCarriage : kFrame;
      moving.push_back(MakeSolidBox(box.min, box.max, colour));
    }
    Replace("moving", std::move(moving));

    Layer arm;
    if (scene.has_arm) {
      for (size_t i = 0; i + 1 < scene.arm_joints.size(); ++i) {
        const bool last = i + 2 == scene.arm_joints.size();
        arm.push_back(MakeCylinder(scene.arm_joints[i], scene.arm_joints[i + 1], last ? 12.0 : 32.0,
                                   last ? kTool : kArm));
      }
      for (size_t i = 0; i + 1 < scene.arm_joints.size(); ++i) arm.push_back(MakeSphere(scene.arm_joints[i], 40.0, kJoint));
    }
    // The tool: the nozzle's spray direction, or the picking head's approach.
    arm.push_back(MakeArrow(scene.tool_position, scene.tool_position + 80.0 * scene.tool_axis, kTool, 0.06));
    Replace("arm", std::move(arm));

    Layer frustums;
    for (const auto& f : scene.frustums) frustums.push_back(MakeFrustum(f.apex, f.corner_rays, f.depth_mm, kFrustum));
    Replace("frustums", std::move(frustums));
  }

  if (scene.flowers_revision != flowers_revision_ || state.selection.flower_id != selected_flower_) {
    flowers_revision_ = scene.flowers_revision;
    selected_flower_ = state.selection.flower_id;
    Layer flowers;
    markers_.clear();
    for (const auto& flower : scene.flowers) {
      const bool selected = flower.id == state.selection.flower_id;
      const Rgb colour = selected ? kSelected : flower.checking ? kChecking : flower.reachable ? kReachable : kUnreachable;
      flowers.push_back(MakeDisc(flower.pistil, flower.growth_axis, flower.radius_mm, colour, 0.9));
      flowers.push_back(MakeArrow(flower.pistil, flower.pistil + 70.0 * flower.growth_axis, colour, 0.05));
      // A 3-sigma ellipsoid so millimetre uncertainties stay visible at rig scale.
      flowers.push_back(MakeEllipsoid(flower.pistil, 9.0 * flower.covariance, colour, 0.25));
      markers_.push_back({flower.id, flower.pistil, flower.reachable, flower.checking});
    }
    Replace("flowers", std::move(flowers));
    Layer path;
    if (scene.approach_path.size() >= 2) path.push_back(MakePolyline(scene.approach_path, kPath, 3.0));
    Replace("path", std::move(path));
  }

  if (scene.cloud_revision != cloud_revision_) {
    cloud_revision_ = scene.cloud_revision;
    Layer cloud;
    if (scene.cloud && !scene.cloud->points.empty()) cloud.push_back(MakePointCloud(scene.cloud->points, scene.cloud->colours, 2.0));
    Replace("cloud", std::move(cloud));
  }

  const Settings& s = state.settings;
  SetVisible("grid", s.scene_show_grid);
  SetVisible("frame", s.scene_show_rig);
  SetVisible("moving", s.scene_show_rig);
  SetVisible("arm", s.scene_show_rig);
  SetVisible("limits", s.scene_show_workspace);
  SetVisible("frustums", s.scene_show_frustums);
  SetVisible("flowers", s.scene_show_flowers);
  SetVisible("path", s.scene_show_path);
  SetVisible("cloud", s.scene_show_point_cloud);
}

nlohmann::json SceneActors::LayerCounts() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, actors] : layers_) {
    const bool visible = visible_.count(name) ? visible_.at(name) : true;
    out[name] = visible ? static_cast<int>(actors.size()) : 0;
  }
  return out;
}

int SceneActors::VisibleActorCount() const {
  int count = 0;
  for (const auto& [name, actors] : layers_) {
    const bool visible = visible_.count(name) ? visible_.at(name) : true;
    if (visible) count += static_cast<int>(actors.size());
  }
  return count;
}

}  // namespace anthesis::gui
