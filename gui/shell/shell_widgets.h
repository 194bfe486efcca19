// The station's frame around the panels: the menu bar, the status bar (rig state, camera fps,
// run state, task progress), the toasts, the shortcuts help, and the keyboard shortcuts that
// post actions.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "gui/panels/panel.h"

namespace anthesis::gui {

struct Shortcut {
  std::string keys;  // "Ctrl+S"
  std::string what;  // "save settings and layout"
};
// Every shortcut, as the help window and docs/gui.md list them.
const std::vector<Shortcut>& ShortcutTable();

// Global shortcuts (panel toggles, save, quit, help); ignored while a text field has focus.
void HandleShortcuts(PanelContext& context, const std::vector<PanelInfo>& panels, bool* show_help);

// The machine's keys: Esc / Pause = STOP; with machine.keyboard_jog, the arrows and
// PageUp/PageDown jog the gantry's X, Y and Z while held (released = stopped), Shift+key steps.
class KeyboardJog {
 public:
  void Handle(PanelContext& context);

 private:
  std::map<int, bool> held_;  // GLFW key -> jog started by it
};

// Returns the bar's height.
float DrawMenuBar(PanelContext& context, const std::vector<PanelInfo>& panels, bool* show_help);
float DrawStatusBar(PanelContext& context);
void DrawToasts(PanelContext& context, float top);
void DrawHelpWindow(PanelContext& context, bool* open);

}  // namespace anthesis::gui
