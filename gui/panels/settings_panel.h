// Every setting in one table, edited in place; changes go through SetSetting actions so the
// same validation applies as in scripts and the settings file.
#pragma once

#include <map>
#include <string>

#include "gui/panels/panel.h"

namespace anthesis::gui {

class SettingsPanel : public Panel {
 public:
  PanelInfo info() const override;
  void Draw(PanelContext& context) override;

 private:
  std::map<std::string, std::string> editing_;  // text being typed, by key
};

}  // namespace anthesis::gui
