#include "gui/vtk/scene_actors.h"

#include <cmath>

#include <vtkActor.h>
#include <vtkRenderer.h>

#include "gui/vtk/vtk_shapes.h"

namespace anthesis::gui {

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
  if (!grid_built_) {
    const Eigen::Vector3d centre = bounds_.Centre();
    const double half = 0.5 * std::max(bounds_.max.x() - bounds_.min.x(), bounds_.max.y() - bounds_.min.y());
    Layer grid;
    grid.push_back(MakeGrid(centre.head<2>(), half + 100.0, 100.0, bounds_.min.z(), {0.45, 0.50, 0.55}));
    for (auto& axis : MakeAxes(Eigen::Isometry3d::Identity(), 150.0)) grid.push_back(axis);
    Replace("grid", std::move(grid));
    grid_built_ = true;
  }
  SetVisible("grid", state.settings.scene_show_grid);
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
