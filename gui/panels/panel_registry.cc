#include "gui/panels/panel_registry.h"

#include "gui/panels/calibration_panel.h"
#include "gui/panels/camera_panel.h"
#include "gui/panels/log_panel.h"
#include "gui/panels/machine_panel.h"
#include "gui/panels/scene_panel.h"
#include "gui/panels/settings_panel.h"

namespace anthesis::gui {

std::vector<std::unique_ptr<Panel>> CreatePanels() {
  std::vector<std::unique_ptr<Panel>> panels;
  panels.push_back(std::make_unique<CameraPanel>());
  panels.push_back(std::make_unique<ScenePanel>());
  panels.push_back(std::make_unique<CalibrationPanel>());
  panels.push_back(std::make_unique<MachinePanel>());
  panels.push_back(std::make_unique<LogPanel>());
  panels.push_back(std::make_unique<SettingsPanel>());
  return panels;
}

std::vector<PanelInfo> PanelInfos(const std::vector<std::unique_ptr<Panel>>& panels) {
  std::vector<PanelInfo> infos;
  for (const auto& panel : panels) infos.push_back(panel->info());
  return infos;
}

}  // namespace anthesis::gui
