#include "gui/shell/shell_widgets.h"

#include <algorithm>
#include <cstdio>

#include "gui/panels/machine_panel.h"

#include <GLFW/glfw3.h>
#include <imgui.h>

namespace anthesis::gui {

namespace {

ImVec4 SeverityColour(Severity severity) {
  switch (severity) {
    case Severity::kError: return ImVec4(0.55f, 0.12f, 0.12f, 0.95f);
    case Severity::kWarning: return ImVec4(0.50f, 0.38f, 0.08f, 0.95f);
    case Severity::kInfo: return ImVec4(0.14f, 0.26f, 0.36f, 0.95f);
  }
  return ImVec4(0.2f, 0.2f, 0.2f, 0.95f);
}

bool CtrlPressed(int key) {
  const ImGuiIO& io = ImGui::GetIO();
  return io.KeyCtrl && !io.KeyAlt && ImGui::IsKeyPressed(key, false);
}

}  // namespace

const std::vector<Shortcut>& ShortcutTable() {
  static const std::vector<Shortcut> table = {
      {"F1", "show or hide this list of shortcuts"},
      {"Ctrl+1 ... Ctrl+9", "show and bring to front the n-th panel (View menu order)"},
      {"Ctrl+S", "save settings and layout now"},
      {"Ctrl+Q", "quit (settings and layout are saved)"},
      {"Ctrl+Shift+R", "reset the layout"},
      {"Ctrl+Shift+X", "dismiss all notifications"},
      {"Esc or Pause", "STOP: hold every controller (Esc only when not typing)"},
      {"Arrows, PageUp/PageDown (held)", "jog the gantry's X, Y, Z continuously; releasing the key stops it"},
      {"Shift + arrows, PageUp/PageDown", "one step jog of the jog step"},
      {"1 ... 6 (over the 3D view)", "view presets: iso, top, front, side, through the rig camera, the flowers"},
      {"Mouse over the 3D view", "left drag turns, middle or Shift+left drag pans, wheel or right drag zooms"},
  };
  return table;
}

void HandleShortcuts(PanelContext& context, const std::vector<PanelInfo>& panels, bool* show_help) {
  const ImGuiIO& io = ImGui::GetIO();
  if (ImGui::IsKeyPressed(GLFW_KEY_F1, false)) *show_help = !*show_help;
  if (io.WantTextInput) return;  // typing in a field is not a shortcut
  for (size_t i = 0; i < panels.size() && i < 9; ++i) {
    if (CtrlPressed(GLFW_KEY_1 + static_cast<int>(i))) {
      context.actions.Post(actions::FocusPanel{panels[i].id});
    }
  }
  if (CtrlPressed(GLFW_KEY_S) && !io.KeyShift) context.actions.Post(actions::SaveSettings{});
  if (CtrlPressed(GLFW_KEY_Q)) context.actions.Post(actions::Quit{});
  if (CtrlPressed(GLFW_KEY_R) && io.KeyShift) context.actions.Post(actions::ResetLayout{});
  if (CtrlPressed(GLFW_KEY_X) && io.KeyShift) context.actions.Post(actions::DismissToasts{});
}

void KeyboardJog::Handle(PanelContext& context) {
  const AppState& state = context.state;
  const ImGuiIO& io = ImGui::GetIO();
  if (ImGui::IsKeyPressed(GLFW_KEY_PAUSE, false) || (!io.WantTextInput && ImGui::IsKeyPressed(GLFW_KEY_ESCAPE, false))) {
    context.actions.Post(actions::StopAll{});
  }
  struct Binding {
    int key;
    const char* axis;
    double direction;
  };
  static constexpr Binding kBindings[] = {{GLFW_KEY_RIGHT, "X", 1.0},    {GLFW_KEY_LEFT, "X", -1.0},
                                          {GLFW_KEY_UP, "Y", 1.0},       {GLFW_KEY_DOWN, "Y", -1.0},
                                          {GLFW_KEY_PAGE_UP, "Z", 1.0},  {GLFW_KEY_PAGE_DOWN, "Z", -1.0}};
  const ControllerView* gantry = nullptr;
  for (const auto& c : state.rig.controllers) {
    if (c.role == "gantry") gantry = &c;
  }
  for (const Binding& b : kBindings) {
    // Releases always stop, whatever else changed since the press.
    if (held_[b.key] && !ImGui::IsKeyDown(b.key)) {
      held_[b.key] = false;
      if (gantry != nullptr) context.actions.Post(actions::JogStop{gantry->name});
      continue;
    }
    if (!state.settings.keyboard_jog || io.WantTextInput || gantry == nullptr || !gantry->connected) continue;
    const bool has_axis = std::any_of(gantry->axes.begin(), gantry->axes.end(),
                                      [&](const AxisView& a) { return a.letter == b.axis[0]; });
    if (!has_axis || !ImGui::IsKeyPressed(b.key, false)) continue;
    if (io.KeyShift) {
      context.actions.Post(actions::JogStep{b.axis, b.direction * state.settings.jog_step_mm, gantry->name});
    } else {
      held_[b.key] = true;
      context.actions.Post(actions::JogStart{b.axis, b.direction, gantry->name});
    }
  }
}

float DrawMenuBar(PanelContext& context, const std::vector<PanelInfo>& panels, bool* show_help) {
  const AppState& state = context.state;
  float height = 0.0f;
  if (!ImGui::BeginMainMenuBar()) return height;
  height = ImGui::GetWindowSize().y;
  if (ImGui::BeginMenu("File")) {
    if (ImGui::MenuItem("Save settings", "Ctrl+S", false, !state.config_dir.empty())) {
      context.actions.Post(actions::SaveSettings{});
    }
    ImGui::Separator();
    if (ImGui::MenuItem("Quit", "Ctrl+Q")) context.actions.Post(actions::Quit{});
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("View")) {
    for (size_t i = 0; i < panels.size(); ++i) {
      const auto it = state.panels.find(panels[i].id);
      const bool visible = it != state.panels.end() && it->second.visible;
      char shortcut[16] = "";
      if (i < 9) std::snprintf(shortcut, sizeof(shortcut), "Ctrl+%zu", i + 1);
      if (ImGui::MenuItem(panels[i].title.c_str(), shortcut, visible)) {
        context.actions.Post(actions::ShowPanel{panels[i].id, !visible});
      }
    }
    ImGui::Separator();
    if (ImGui::BeginMenu("3D view")) {
      for (const char* preset : {"iso", "top", "front", "side", "camera", "flowers"}) {
        if (ImGui::MenuItem(preset)) context.actions.Post(actions::SetViewPreset{preset});
      }
      ImGui::EndMenu();
    }
    if (ImGui::BeginMenu("Interface scale")) {
      for (const char* scale : {"0", "1", "1.25", "1.5", "2"}) {
        const bool current = *GetSetting(state.settings, "ui.scale") == scale;
        if (ImGui::MenuItem(std::string(scale) == "0" ? "follow the monitor" : scale, nullptr, current)) {
          context.actions.Post(actions::SetSetting{"ui.scale", scale});
        }
      }
      ImGui::EndMenu();
    }
    if (ImGui::MenuItem("Reset layout", "Ctrl+Shift+R")) context.actions.Post(actions::ResetLayout{});
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Help")) {
    if (ImGui::MenuItem("Keyboard shortcuts", "F1", *show_help)) *show_help = !*show_help;
    ImGui::EndMenu();
  }
  // The STOP is always on screen, at the right end of the menu bar.
  const float stop_width = 110.0f * context.fonts.scale;
  ImGui::SetCursorPosX(ImGui::GetWindowWidth() - stop_width - ImGui::GetStyle().WindowPadding.x);
  const ImVec2 stop_pos = ImGui::GetCursorScreenPos();
  StopButton(context, stop_width, 0.0f);
  context.ui["menu_stop_rect"] = {stop_pos.x, stop_pos.y, stop_width, ImGui::GetItemRectSize().y};
  ImGui::EndMainMenuBar();
  return height;
}

float DrawStatusBar(PanelContext& context) {
  const AppState& state = context.state;
  const ImGuiViewport* viewport = ImGui::GetMainViewport();
  const float height = ImGui::GetFrameHeight() + 2.0f * ImGui::GetStyle().WindowPadding.y * 0.5f;
  ImGui::SetNextWindowPos(ImVec2(viewport->Pos.x, viewport->Pos.y + viewport->Size.y - height));
  ImGui::SetNextWindowSize(ImVec2(viewport->Size.x, height));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding,
                      ImVec2(ImGui::GetStyle().WindowPadding.x, ImGui::GetStyle().WindowPadding.y * 0.5f));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowRounding, 0.0f);
  ImGui::Begin("##status_bar", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoBringToFrontOnFocus);
  nlohmann::json& ui = context.ui["status_bar"];
  ui["rect"] = {viewport->Pos.x, viewport->Pos.y + viewport->Size.y - height, viewport->Size.x, height};

  ImGui::AlignTextToFramePadding();
  ImGui::Text("UI %.0f fps (p95 %.1f ms)", state.frame.fps, state.frame.p95_ms);
  // Progress bars of the running (and just finished) tasks.
  for (const TaskView& task : state.tasks) {
    ImGui::SameLine();
    ImGui::TextDisabled("|");
    ImGui::SameLine();
    char overlay[128];
    if (task.status == TaskStatus::kRunning) {
      std::snprintf(overlay, sizeof(overlay), "%s %.0f%% %s", task.name.c_str(), task.fraction * 100.0,
                    task.stage.c_str());
    } else {
      std::snprintf(overlay, sizeof(overlay), "%s: %s", task.name.c_str(), TaskStatusName(task.status));
    }
    ImGui::ProgressBar(static_cast<float>(task.fraction), ImVec2(260.0f * context.fonts.scale, 0), overlay);
    if (task.status == TaskStatus::kRunning && task.cancellable) {
      ImGui::SameLine();
      ImGui::PushID(task.id);
      if (ImGui::SmallButton("Cancel")) context.actions.Post(actions::CancelTask{task.id});
      ImGui::PopID();
    }
  }
  // The calibration solve runs on the session's own worker, not as a task.
  if (state.calibration.solve_state == "running") {
    ImGui::SameLine();
    ImGui::TextDisabled("|");
    ImGui::SameLine();
    char overlay[128];
    std::snprintf(overlay, sizeof(overlay), "Calibration solve %.0f%% %s", state.calibration.solve_fraction * 100.0,
                  state.calibration.solve_stage.c_str());
    ImGui::ProgressBar(static_cast<float>(state.calibration.solve_fraction), ImVec2(260.0f * context.fonts.scale, 0),
                       overlay);
    ImGui::SameLine();
    if (ImGui::SmallButton("Cancel##calibration")) context.actions.Post(actions::CalibCancel{});
  }
  // The camera-to-rig step's moves and captures are stepped by the Controller, not a task.
  if (state.calibration_rig.phase == "moving" || state.calibration_rig.phase == "settling") {
    ImGui::SameLine();
    ImGui::TextDisabled("|");
    ImGui::SameLine();
    char overlay[160];
    std::snprintf(overlay, sizeof(overlay), "Camera to rig %.0f%% %s", state.calibration_rig.fraction * 100.0,
                  state.calibration_rig.stage.c_str());
    ImGui::ProgressBar(static_cast<float>(state.calibration_rig.fraction), ImVec2(260.0f * context.fonts.scale, 0), overlay);
    ImGui::SameLine();
    if (ImGui::SmallButton("Cancel##rig")) context.actions.Post(actions::CalibRigCancel{});
  }
  ImGui::End();
  ImGui::PopStyleVar(2);
  return height;
}

void DrawToasts(PanelContext& context, float top) {
  const AppState& state = context.state;
  const ImGuiViewport* viewport = ImGui::GetMainViewport();
  const float width = 380.0f * context.fonts.scale;
  float y = viewport->Pos.y + top + 8.0f;
  nlohmann::json shown = nlohmann::json::array();
  // Newest on top, at most five at once.
  int count = 0;
  for (auto it = state.toasts.rbegin(); it != state.toasts.rend() && count < 5; ++it, ++count) {
    const Notice& toast = *it;
    ImGui::SetNextWindowPos(ImVec2(viewport->Pos.x + viewport->Size.x - width - 12.0f, y));
    ImGui::SetNextWindowSize(ImVec2(width, 0));
    ImGui::SetNextWindowBgAlpha(0.95f);
    ImGui::PushStyleColor(ImGuiCol_WindowBg, SeverityColour(toast.severity));
    const std::string id = "##toast_" + std::to_string(toast.id);
    ImGui::Begin(id.c_str(), nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                     ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_AlwaysAutoResize |
                     ImGuiWindowFlags_NoNav);
    ImGui::PushTextWrapPos(width - 16.0f);
    ImGui::TextUnformatted(SeverityName(toast.severity));
    ImGui::SameLine();
    ImGui::TextWrapped("%s", toast.text.c_str());
    ImGui::PopTextWrapPos();
    const ImVec2 pos = ImGui::GetWindowPos();
    const ImVec2 size = ImGui::GetWindowSize();
    ImGui::End();
    ImGui::PopStyleColor();
    shown.push_back({{"id", toast.id}, {"rect", {pos.x, pos.y, size.x, size.y}}});
    y += size.y + 6.0f;
  }
  context.ui["toasts"] = shown;
}

void DrawHelpWindow(PanelContext& context, bool* open) {
  if (!*open) return;
  ImGui::SetNextWindowSize(ImVec2(560.0f * context.fonts.scale, 0), ImGuiCond_Appearing);
  ImGui::SetNextWindowPos(ImGui::GetMainViewport()->GetCenter(), ImGuiCond_Appearing, ImVec2(0.5f, 0.5f));
  if (ImGui::Begin("Keyboard shortcuts", open, ImGuiWindowFlags_AlwaysAutoResize)) {
    if (ImGui::BeginTable("##shortcuts", 2, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV)) {
      for (const Shortcut& s : ShortcutTable()) {
        ImGui::TableNextRow();
        ImGui::TableSetColumnIndex(0);
        ImGui::TextUnformatted(s.keys.c_str());
        ImGui::TableSetColumnIndex(1);
        ImGui::TextWrapped("%s", s.what.c_str());
      }
      ImGui::EndTable();
    }
  }
  ImGui::End();
  context.ui["help_open"] = *open;
}

}  // namespace anthesis::gui
