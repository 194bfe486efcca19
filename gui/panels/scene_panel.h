// The 3D scene: the rig, cameras, point cloud, flower markers and paths in a VTK view inside the
// panel, with camera presets and mouse orbit/pan/zoom.
#pragma once

#include <memory>

#include "gui/panels/panel.h"

namespace anthesis::gui {

class VtkViewport;
class SceneActors;

class ScenePanel : public Panel {
 public:
  ScenePanel();
  ~ScenePanel() override;
  PanelInfo info() const override;
  void Draw(PanelContext& context) override;

 private:
  void ApplyViewRequest(const AppState& state);
  void ApplyPreset(const AppState& state, const std::string& preset);
  void ForwardMouse(double origin_x, double origin_y, bool hovered);

  std::unique_ptr<VtkViewport> viewport_;
  std::unique_ptr<SceneActors> actors_;
  uint64_t applied_view_revision_ = 0;
  bool view_initialised_ = false;
  bool dragging_[3] = {false, false, false};
};

}  // namespace anthesis::gui
