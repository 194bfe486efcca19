// Keeps the 3D view's VTK actors in step with the AppState: each layer (grid, rig, frustums,
// point cloud, flowers, path, workspace) is rebuilt only when its inputs change, and shown or
// hidden by the scene.* settings.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <vtkSmartPointer.h>

#include "gui/app/app_state.h"

class vtkActor;
class vtkRenderer;

namespace anthesis::gui {

// A marker the scene drew, for the dump and for clicking: which flower, where in the world.
struct SceneMarker {
  int flower_id = -1;
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  bool reachable = true;
  bool checking = false;  // drawn grey until the reach checker answers
};

class SceneActors {
 public:
  explicit SceneActors(vtkRenderer* renderer);

  void Sync(const AppState& state);

  const std::vector<SceneMarker>& markers() const { return markers_; }
  // Counts per layer for the dump ("grid": 4, "flowers": 9...).
  nlohmann::json LayerCounts() const;
  int VisibleActorCount() const;

 private:
  using Layer = std::vector<vtkSmartPointer<vtkActor>>;
  void Replace(const std::string& name, Layer actors);
  void SetVisible(const std::string& name, bool visible);

  vtkRenderer* renderer_;
  std::map<std::string, Layer> layers_;
  std::map<std::string, bool> visible_;
  std::vector<SceneMarker> markers_;
  uint64_t structure_revision_ = ~0ull;
  uint64_t pose_revision_ = ~0ull;
  uint64_t flowers_revision_ = ~0ull;
  uint64_t cloud_revision_ = ~0ull;
  int selected_flower_ = -2;
};

}  // namespace anthesis::gui
