// The Machine panel: per controller (gantry, arm) the port and connection, the GRBL state and
// positions, alarms with their meaning and the way out, home / unlock / hold / resume / reset,
// step and hold-to-jog buttons (the dead-man: releasing the button stops the jog), a line to
// send, the end-effector's actions, and the STOP that holds every controller.
#pragma once

#include <map>
#include <string>

#include "gui/panels/panel.h"

namespace anthesis::gui {

class MachinePanel : public Panel {
 public:
  PanelInfo info() const override;
  void Draw(PanelContext& context) override;

 private:
  void DrawController(PanelContext& context, const ControllerView& view);
  void DrawJog(PanelContext& context, const ControllerView& view);
  void DrawEndEffector(PanelContext& context);

  std::map<std::string, std::string> chosen_port_;  // by controller
  std::map<std::string, std::string> line_to_send_;
};

// Draws the big red STOP button (menu bar and Machine panel); returns true when pressed.
bool StopButton(PanelContext& context, float width, float height);

}  // namespace anthesis::gui
