// The one list of the station's panels, in the order their tabs and View-menu entries appear.
#pragma once

#include <memory>
#include <vector>

#include "gui/panels/panel.h"

namespace anthesis::gui {

// Creates every panel; call with the GL context current (some own GL or VTK resources).
std::vector<std::unique_ptr<Panel>> CreatePanels();

std::vector<PanelInfo> PanelInfos(const std::vector<std::unique_ptr<Panel>>& panels);

}  // namespace anthesis::gui
