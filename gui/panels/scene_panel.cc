#include "gui/panels/scene_panel.h"

#include <cmath>

#include <imgui.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>

#include "calibration/base/timing.h"
#include "gui/vtk/scene_actors.h"
#include "gui/vtk/vtk_viewport.h"

namespace anthesis::gui {

namespace {

void SettingCheckbox(PanelContext& context, const char* label, const char* key, bool value) {
  bool v = value;
  if (ImGui::Checkbox(label, &v)) {
    context.actions.Post(actions::SetSetting{key, v ? "true" : "false"});
  }
}

nlohmann::json Vec(const std::array<double, 3>& v) { return {v[0], v[1], v[2]}; }

}  // namespace

ScenePanel::ScenePanel()
    : viewport_(std::make_unique<VtkViewport>()),
      actors_(std::make_unique<SceneActors>(viewport_->renderer())) {}

ScenePanel::~ScenePanel() = default;

PanelInfo ScenePanel::info() const { return {"scene", "3D Scene", DockArea::kRight, true}; }

void ScenePanel::ApplyPreset(const AppState& state, const std::string& preset) {
  const SceneContent& scene = state.scene;
  vtkCamera* camera = viewport_->camera();
  if (preset == "camera" && !scene.frustums.empty()) {
    // Look through the rig's first camera, with its field of view.
    const SceneFrustum& f = scene.frustums.front();
    const Eigen::Vector3d focal = f.apex + f.optical_axis * 500.0;
    camera->SetPosition(f.apex.x(), f.apex.y(), f.apex.z());
    camera->SetFocalPoint(focal.x(), focal.y(), focal.z());
    camera->SetViewUp(f.image_up.x(), f.image_up.y(), f.image_up.z());
    camera->SetViewAngle(f.vertical_fov_deg);
    viewport_->renderer()->ResetCameraClippingRange();
    return;
  }
  Eigen::Vector3d lo = scene.bounds_min, hi = scene.bounds_max;
  if (preset == "flowers" && !scene.flowers.empty()) {
    // The located flowers and the camera that saw them, seen from beside that camera.
    lo = hi = scene.flowers.front().pistil;
    for (const auto& f : scene.flowers) {
      lo = lo.cwiseMin(f.pistil);
      hi = hi.cwiseMax(f.pistil);
    }
    if (!scene.frustums.empty()) {
      lo = lo.cwiseMin(scene.frustums.front().apex);
      hi = hi.cwiseMax(scene.frustums.front().apex);
    }
    lo -= Eigen::Vector3d::Constant(60.0);
    hi += Eigen::Vector3d::Constant(60.0);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  // Far enough that the bounding sphere fits the narrower of the two fields of view.
  const double radius = 0.5 * (hi - lo).norm();
  const double aspect = viewport_->height() > 0 ? static_cast<double>(viewport_->width()) / viewport_->height() : 1.5;
  const double half_v = 15.0 * M_PI / 180.0;
  const double half_h = std::atan(std::tan(half_v) * aspect);
  const double distance = std::max(300.0, 1.05 * radius / std::sin(std::min(half_v, half_h)));
  Eigen::Vector3d direction(1.0, -1.3, 0.9);  // iso: from the front right, above
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (preset == "top") {
    direction = Eigen::Vector3d(0, 0, 1);
    up = Eigen::Vector3d::UnitY();
  } else if (preset == "flowers" && !scene.frustums.empty()) {
    // From behind and above the camera, turned a little to the side.
    const SceneFrustum& f = scene.frustums.front();
    direction = -f.optical_axis + 0.6 * f.image_up + 0.4 * f.optical_axis.cross(f.image_up);
  } else if (preset == "front") {
    direction = Eigen::Vector3d(0, -1, 0.05);
  } else if (preset == "side") {
    direction = Eigen::Vector3d(1, 0, 0.05);
  }
  direction.normalize();
  const Eigen::Vector3d eye = centre + direction * distance;
  camera->SetFocalPoint(centre.x(), centre.y(), centre.z());
  camera->SetPosition(eye.x(), eye.y(), eye.z());
  camera->SetViewUp(up.x(), up.y(), up.z());
  camera->SetViewAngle(30.0);
  viewport_->renderer()->ResetCameraClippingRange();
}

void ScenePanel::ApplyViewRequest(const AppState& state) {
  if (!view_initialised_) {
    ApplyPreset(state, state.scene_view.preset);
    view_initialised_ = true;
  }
  if (state.scene_view.revision == applied_view_revision_) return;
  applied_view_revision_ = state.scene_view.revision;
  const SceneViewRequest& request = state.scene_view;
  if (!request.is_orbit) {
    ApplyPreset(state, request.preset);
    return;
  }
  vtkCamera* camera = viewport_->camera();
  camera->Azimuth(request.azimuth_deg);
  camera->Elevation(request.elevation_deg);
  camera->OrthogonalizeViewUp();
  camera->Dolly(request.zoom);
  viewport_->renderer()->ResetCameraClippingRange();
}

void ScenePanel::ForwardMouse(double origin_x, double origin_y, bool hovered) {
  const ImGuiIO& io = ImGui::GetIO();
  const double x = io.MousePos.x - origin_x;
  const double y = io.MousePos.y - origin_y;
  const VtkViewport::Button buttons[3] = {VtkViewport::Button::kLeft, VtkViewport::Button::kRight,
                                          VtkViewport::Button::kMiddle};
  bool any_drag = false;
  for (int b = 0; b < 3; ++b) {
    if (hovered && ImGui::IsMouseClicked(b)) {
      dragging_[b] = true;
      viewport_->MouseButton(buttons[b], true, x, y, io.KeyCtrl, io.KeyShift);
    }
    if (dragging_[b] && !ImGui::IsMouseDown(b)) {
      dragging_[b] = false;
      viewport_->MouseButton(buttons[b], false, x, y, io.KeyCtrl, io.KeyShift);
    }
    any_drag = any_drag || dragging_[b];
  }
  if (any_drag || hovered) viewport_->MouseMove(x, y, io.KeyCtrl, io.KeyShift);
  if (hovered && io.MouseWheel != 0.0f) viewport_->MouseWheel(io.MouseWheel, x, y);
}

void ScenePanel::Draw(PanelContext& context) {
  const AppState& state = context.state;
  const Settings& s = state.settings;

  // Toolbar: presets and layers.
  const char* presets[][2] = {{"Iso", "iso"},       {"Top", "top"},       {"Front", "front"},
                              {"Side", "side"},     {"Camera", "camera"}, {"Flowers", "flowers"}};
  for (const auto& preset : presets) {
    if (ImGui::SmallButton(preset[0])) context.actions.Post(actions::SetViewPreset{preset[1]});
    ImGui::SameLine();
  }
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  SettingCheckbox(context, "Rig", "scene.show_rig", s.scene_show_rig);
  ImGui::SameLine();
  SettingCheckbox(context, "Cameras", "scene.show_frustums", s.scene_show_frustums);
  ImGui::SameLine();
  SettingCheckbox(context, "Points", "scene.show_point_cloud", s.scene_show_point_cloud);
  ImGui::SameLine();
  SettingCheckbox(context, "Flowers", "scene.show_flowers", s.scene_show_flowers);
  ImGui::SameLine();
  SettingCheckbox(context, "Path", "scene.show_path", s.scene_show_path);
  ImGui::SameLine();
  SettingCheckbox(context, "Limits", "scene.show_workspace", s.scene_show_workspace);
  ImGui::SameLine();
  SettingCheckbox(context, "Grid", "scene.show_grid", s.scene_show_grid);
  if (state.scene.reach.checking > 0) {
    // Grey markers: their approach is being planned on the reach worker.
    ImGui::SameLine();
    ImGui::TextDisabled("checking reach of %d", state.scene.reach.checking);
  }

  actors_->Sync(state);
  ApplyViewRequest(state);

  const ImVec2 avail = ImGui::GetContentRegionAvail();
  const int width = std::max(16, static_cast<int>(avail.x));
  const int height = std::max(16, static_cast<int>(avail.y));
  // Only when something changed: resetting the clipping range touches the camera.
  if (viewport_->NeedsRender(width, height)) viewport_->renderer()->ResetCameraClippingRange();
  Stopwatch render_clock;
  const unsigned int texture = viewport_->Render(width, height);
  context.scene_render_ms += render_clock.ElapsedMs();

  const ImVec2 origin = ImGui::GetCursorScreenPos();
  if (texture != 0) {
    ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(texture)),
                 ImVec2(static_cast<float>(width), static_cast<float>(height)), ImVec2(0, 1), ImVec2(1, 0));
  } else {
    ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "The 3D view could not be rendered (OpenGL).");
  }
  const bool hovered = ImGui::IsItemHovered();
  ForwardMouse(origin.x, origin.y, hovered);

  // Keys while the view is hovered: presets, as in most 3D tools.
  if (hovered && !ImGui::GetIO().WantTextInput) {
    const char* keyed[] = {"iso", "top", "front", "side", "camera", "flowers"};
    for (int i = 0; i < 6; ++i) {
      if (ImGui::IsKeyPressed(static_cast<ImGuiKey>('1' + i), false)) {
        context.actions.Post(actions::SetViewPreset{keyed[i]});
      }
    }
  }

  nlohmann::json& ui = context.ui["scene"];
  ui["viewport_rect"] = {origin.x, origin.y, width, height};
  ui["rendered"] = texture != 0;
  ui["renders"] = viewport_->renders();
  ui["camera"] = {{"position", Vec(viewport_->CameraPosition())},
                  {"focal_point", Vec(viewport_->CameraFocalPoint())}};
  ui["layers"] = actors_->LayerCounts();
  ui["visible_actors"] = actors_->VisibleActorCount();
  nlohmann::json markers = nlohmann::json::array();
  for (const auto& marker : actors_->markers()) {
    nlohmann::json m = {{"flower_id", marker.flower_id}, {"reachable", marker.reachable}, {"checking", marker.checking}};
    if (auto p = viewport_->WorldToViewport(marker.position_world)) {
      m["screen"] = {origin.x + p->x(), origin.y + p->y()};
    }
    markers.push_back(m);
  }
  ui["markers"] = markers;
}

}  // namespace anthesis::gui
