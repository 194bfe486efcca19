// The fixed dock-like layout (Debian's ImGui 1.86 has no docking branch): four areas, left and
// right above, bottom-left and bottom-right below, separated by draggable splitters. Each area
// shows its visible panels as tabs; a tab's context menu moves the panel to another area, its
// close button hides it. Empty areas give their room to their neighbours.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "gui/panels/panel.h"

namespace anthesis::gui {

struct ScreenRect {
  float x = 0, y = 0, w = 0, h = 0;
};

class DockLayout {
 public:
  // Draws every area between the menu bar and the status bar.
  void Draw(PanelContext& context, const std::vector<std::unique_ptr<Panel>>& panels, float top,
            float bottom);

 private:
  void DrawArea(PanelContext& context, const std::vector<std::unique_ptr<Panel>>& panels,
                DockArea area, const ScreenRect& rect);
  void DrawSplitter(PanelContext& context, const char* id, const ScreenRect& rect, bool vertical,
                    float origin, float extent);

  std::map<DockArea, std::string> shown_front_;  // the tab each area showed last frame
};

}  // namespace anthesis::gui
