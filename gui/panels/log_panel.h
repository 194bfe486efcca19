// The log: every notice the station raised (info, warnings, errors), newest at the bottom,
// with a severity filter.
#pragma once

#include "gui/panels/panel.h"

namespace anthesis::gui {

class LogPanel : public Panel {
 public:
  PanelInfo info() const override;
  void Draw(PanelContext& context) override;

 private:
  bool show_info_ = true;
  bool show_warnings_ = true;
  bool show_errors_ = true;
  bool follow_ = true;
  uint64_t last_seen_id_ = 0;
};

}  // namespace anthesis::gui
