// A panel of the station: one class per file pair in gui/panels/, all registered in
// panel_registry.cc. A panel draws from a read-only AppState and posts Actions; it computes
// nothing itself (no detection, no kinematics, no solving), keeping only widget-local state
// such as a text field being edited or a texture of the latest frame.
#pragma once

#include <nlohmann/json.hpp>

#include "gui/app/action_queue.h"
#include "gui/app/app_state.h"
#include "gui/app/controller.h"
#include "gui/shell/window.h"

namespace anthesis::gui {

struct PanelContext {
  const AppState& state;
  ActionSink& actions;
  // Where panels report what they put on screen (rects in window pixels, projected markers);
  // the off-screen mode dumps it under "ui" so tests can find pixels in the screenshots.
  nlohmann::json& ui;
  const Fonts& fonts;
  // Filled by the frame loop for the frame benchmark: time spent in VTK renders.
  double& scene_render_ms;
};

class Panel {
 public:
  virtual ~Panel() = default;
  virtual PanelInfo info() const = 0;
  // Draws the panel's content inside its tab (the window is already begun).
  virtual void Draw(PanelContext& context) = 0;
};

}  // namespace anthesis::gui
