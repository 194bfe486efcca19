#include "gui/panels/machine_panel.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include <imgui.h>

namespace anthesis::gui {

namespace {

ImVec4 StateColour(const std::string& state) {
  if (state == "Idle") return ImVec4(0.30f, 0.80f, 0.40f, 1.0f);
  if (state == "Run" || state == "Jog" || state == "Home") return ImVec4(0.35f, 0.65f, 1.00f, 1.0f);
  if (state == "Hold" || state == "Door" || state == "Check" || state == "Connecting") {
    return ImVec4(1.00f, 0.75f, 0.25f, 1.0f);
  }
  if (state == "Alarm" || state == "Lost" || state == "Failed" || state == "Unresponsive") {
    return ImVec4(1.00f, 0.35f, 0.30f, 1.0f);
  }
  return ImVec4(0.60f, 0.62f, 0.65f, 1.0f);
}

std::string Axis(char letter) { return std::string(1, letter); }

}  // namespace

bool StopButton(PanelContext& context, float width, float height) {
  ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.75f, 0.10f, 0.10f, 1.0f));
  ImGui::PushStyleColor(ImGuiCol_ButtonHovered, ImVec4(0.90f, 0.15f, 0.15f, 1.0f));
  ImGui::PushStyleColor(ImGuiCol_ButtonActive, ImVec4(1.00f, 0.25f, 0.25f, 1.0f));
  const bool pressed = ImGui::Button(context.state.rig.stopped ? "STOPPED" : "STOP", ImVec2(width, height));
  ImGui::PopStyleColor(3);
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Hold every controller now (Esc or Pause key)");
  if (pressed) context.actions.Post(actions::StopAll{});
  return pressed;
}

PanelInfo MachinePanel::info() const { return {"machine", "Machine", DockArea::kBottomLeft, true}; }

void MachinePanel::Draw(PanelContext& context) {
  const AppState& state = context.state;
  const RigState& rig = state.rig;
  if (!rig.profile) {
    ImGui::TextDisabled("No rig profile loaded.");
    return;
  }
  if (context.fonts.large) ImGui::PushFont(context.fonts.large);
  const ImVec2 stop_pos = ImGui::GetCursorScreenPos();
  StopButton(context, 150.0f * context.fonts.scale, 0.0f);
  const ImVec2 stop_size = ImGui::GetItemRectSize();
  if (context.fonts.large) ImGui::PopFont();
  context.ui["machine"]["stop_rect"] = {stop_pos.x, stop_pos.y, stop_size.x, stop_size.y};
  ImGui::SameLine();
  ImGui::BeginGroup();
  ImGui::Text("%s%s", rig.name.c_str(), rig.simulated ? "  (simulated: GRBL emulators on ptys)" : "");
  ImGui::TextDisabled("%s", rig.description.c_str());
  if (rig.stopped) {
    if (ImGui::Button("Resume all")) context.actions.Post(actions::ResumeMachine{"all"});
    ImGui::SameLine();
    if (ImGui::Button("Reset all")) context.actions.Post(actions::SoftReset{"all"});
  }
  // The selected flower's approach: planned and shown first (gantry + arm), moved after a
  // confirmation.
  const SceneFlower* selected = nullptr;
  for (const auto& f : state.scene.flowers) {
    if (f.id == state.selection.flower_id) selected = &f;
  }
  const GotoPlanView& plan = state.goto_plan;
  if (selected != nullptr && rig.profile->arm) {
    char label[64];
    std::snprintf(label, sizeof(label), "Go to flower #%d", selected->id);
    const bool moving = plan.phase == "gantry" || plan.phase == "arm";
    ImGui::BeginDisabled(rig.stopped || moving);
    if (ImGui::Button(label)) {
      context.actions.Post(actions::PlanGoto{selected->id});
      ImGui::OpenPopup("Go to the flower?");
    }
    ImGui::EndDisabled();
    if (moving) {
      ImGui::SameLine();
      ImGui::TextColored(ImVec4(0.9f, 0.8f, 0.3f, 1.0f), "moving: %s", plan.phase.c_str());
    } else if (plan.flower_id == selected->id && !plan.ok && !plan.reason.empty()) {
      ImGui::SameLine();
      ImGui::TextColored(ImVec4(1.0f, 0.5f, 0.4f, 1.0f), "unreachable");
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", plan.reason.c_str());
    }
    if (ImGui::BeginPopupModal("Go to the flower?", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
      const bool ready = plan.ok && plan.flower_id == selected->id;
      if (!ready) {
        ImGui::TextWrapped("%s", plan.reason.empty() ? "planning..." : plan.reason.c_str());
      } else {
        ImGui::Text("Move to the approach start of flower #%d (the path is drawn in the 3D view):", selected->id);
        if (plan.gantry_moves) {
          for (const auto& [axis, to] : plan.gantry_to) {
            ImGui::BulletText("gantry %c %.1f -> %.1f mm", axis, plan.gantry_from.at(axis), to);
          }
          ImGui::BulletText("arm clear of the flowers by %.0f mm while the gantry moves", plan.arm_sweep_clearance_mm);
        } else {
          ImGui::BulletText("the gantry stays where it is");
        }
        ImGui::BulletText("then the arm: %s", plan.arm_line.c_str());
      }
      ImGui::TextDisabled("Keep clear of the machine; STOP (Esc) holds every controller.");
      ImGui::BeginDisabled(!ready);
      if (ImGui::Button("Move")) {
        context.actions.Post(actions::GoToFlower{selected->id, true});
        ImGui::CloseCurrentPopup();
      }
      ImGui::EndDisabled();
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) ImGui::CloseCurrentPopup();
      ImGui::EndPopup();
    }
  }
  ImGui::EndGroup();

  if (ImGui::BeginTabBar("##controllers")) {
    for (const ControllerView& view : rig.controllers) {
      char label[96];
      std::snprintf(label, sizeof(label), "%s: %s###ctl_%s", view.name.c_str(), view.state.c_str(), view.name.c_str());
      if (ImGui::BeginTabItem(label)) {
        DrawController(context, view);
        ImGui::EndTabItem();
      }
    }
    if (rig.profile->end_effector && ImGui::BeginTabItem("End-effector")) {
      DrawEndEffector(context);
      ImGui::EndTabItem();
    }
    ImGui::EndTabBar();
  }
}

void MachinePanel::DrawController(PanelContext& context, const ControllerView& view) {
  const AppState& state = context.state;
  ImGui::PushID(view.name.c_str());
  // Connection.
  std::string& port = chosen_port_[view.name];
  if (port.empty()) port = view.port;
  ImGui::SetNextItemWidth(320.0f * context.fonts.scale);
  if (ImGui::BeginCombo("##port", port.c_str())) {
    for (const auto& candidate : state.rig.ports) {
      if (ImGui::Selectable(candidate.c_str(), candidate == port)) port = candidate;
    }
    ImGui::EndCombo();
  }
  ImGui::SameLine();
  if (view.connected || view.connecting) {
    if (ImGui::Button("Disconnect")) context.actions.Post(actions::DisconnectMachine{view.name});
  } else if (ImGui::Button("Connect")) {
    context.actions.Post(actions::ConnectMachine{view.name, port});
  }
  ImGui::SameLine();
  ImGui::TextColored(StateColour(view.state), "%s", view.state.c_str());
  ImGui::SameLine();
  ImGui::TextDisabled("%s%s%s", view.version.c_str(), view.homed ? "  homed" : "",
                      view.position_trusted && !view.homed ? "  position trusted" : "");

  // Alarm: what it means and the way out, with the buttons that lead there.
  if (view.alarm_code != 0 || view.state == "Alarm") {
    ImGui::PushStyleColor(ImGuiCol_ChildBg, ImVec4(0.35f, 0.07f, 0.07f, 1.0f));
    ImGui::BeginChild("##alarm", ImVec2(0, ImGui::GetTextLineHeightWithSpacing() * 3.6f), true);
    const ImVec2 alarm_pos = ImGui::GetWindowPos();
    const ImVec2 alarm_size = ImGui::GetWindowSize();
    context.ui["machine"]["alarm_rect"] = {alarm_pos.x, alarm_pos.y, alarm_size.x, alarm_size.y};
    if (view.alarm_code != 0) {
      ImGui::TextColored(ImVec4(1.0f, 0.55f, 0.5f, 1.0f), "ALARM %d: %s", view.alarm_code, view.alarm_text.c_str());
    } else {
      ImGui::TextColored(ImVec4(1.0f, 0.55f, 0.5f, 1.0f), "Alarm: %s", view.alarm_text.c_str());
    }
    ImGui::TextWrapped("%s", view.alarm_remedy.c_str());
    ImGui::EndChild();
    ImGui::PopStyleColor();
    context.ui["machine"]["alarm_shown"] = true;
  }
  if (!view.last_error.empty()) ImGui::TextColored(ImVec4(1.0f, 0.6f, 0.4f, 1.0f), "%s", view.last_error.c_str());

  // Positions (the DRO), with where each axis sits between its soft limits.
  if (ImGui::BeginTable("##dro", 4, ImGuiTableFlags_SizingStretchProp)) {
    for (const AxisView& axis : view.axes) {
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      if (context.fonts.large) ImGui::PushFont(context.fonts.large);
      ImGui::Text("%c", axis.letter);
      ImGui::TableSetColumnIndex(1);
      ImGui::Text("%9.3f", axis.position);
      if (context.fonts.large) ImGui::PopFont();
      ImGui::TableSetColumnIndex(2);
      ImGui::TextDisabled("%s  work %.3f", axis.units.c_str(), axis.work_position);
      ImGui::TableSetColumnIndex(3);
      const double span = axis.max - axis.min;
      const float fraction = span > 0 ? static_cast<float>((axis.position - axis.min) / span) : 0.0f;
      char overlay[64];
      std::snprintf(overlay, sizeof(overlay), "%.0f .. %.0f", axis.min, axis.max);
      ImGui::ProgressBar(std::clamp(fraction, 0.0f, 1.0f), ImVec2(-1, 0), overlay);
    }
    ImGui::EndTable();
  }
  ImGui::TextDisabled("feed %.0f  buffers: planner %d, rx %d  pins %s", view.feed, view.planner_free, view.rx_free,
                      view.limit_pins.empty() ? "-" : view.limit_pins.c_str());

  // Commands.
  ImGui::BeginDisabled(!view.connected);
  if (ImGui::Button("Home")) context.actions.Post(actions::HomeMachine{view.name});
  ImGui::SameLine();
  if (ImGui::Button("Unlock")) context.actions.Post(actions::UnlockMachine{view.name});
  ImGui::SameLine();
  if (ImGui::Button("Hold")) context.actions.Post(actions::FeedHold{view.name});
  ImGui::SameLine();
  if (ImGui::Button("Resume")) context.actions.Post(actions::ResumeMachine{view.name});
  ImGui::SameLine();
  if (ImGui::Button("Reset")) context.actions.Post(actions::SoftReset{view.name});
  ImGui::SameLine();
  if (ImGui::Button("Trust position")) ImGui::OpenPopup("Trust position?");
  if (ImGui::BeginPopupModal("Trust position?", nullptr, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::Text("Move without homing, trusting the reported position of %s?", view.name.c_str());
    ImGui::TextDisabled("Only when the machine was homed before and has not moved since.");
    if (ImGui::Button("Trust it")) {
      context.actions.Post(actions::TrustPosition{view.name});
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) ImGui::CloseCurrentPopup();
    ImGui::EndPopup();
  }
  DrawJog(context, view);

  std::string& line = line_to_send_[view.name];
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "%s", line.c_str());
  ImGui::SetNextItemWidth(260.0f * context.fonts.scale);
  const bool entered = ImGui::InputTextWithHint("##line", "G-code or $ line", buffer, sizeof(buffer),
                                                ImGuiInputTextFlags_EnterReturnsTrue);
  line = buffer;
  ImGui::SameLine();
  if ((ImGui::Button("Send") || entered) && !line.empty()) context.actions.Post(actions::SendLine{line, view.name});
  ImGui::EndDisabled();

  if (!view.messages.empty() && ImGui::TreeNode("Controller messages")) {
    if (context.fonts.mono) ImGui::PushFont(context.fonts.mono);
    for (const auto& m : view.messages) ImGui::TextUnformatted(m.c_str());
    if (context.fonts.mono) ImGui::PopFont();
    ImGui::TreePop();
  }
  ImGui::PopID();
}

void MachinePanel::DrawJog(PanelContext& context, const ControllerView& view) {
  const AppState& state = context.state;
  const robot::ControllerProfile* profile = state.rig.profile->FindController(view.name);
  if (profile == nullptr) return;
  const bool degrees = !view.axes.empty() && view.axes.front().units == "deg";
  const double step = degrees ? state.settings.jog_step_deg : state.settings.jog_step_mm;
  const char* step_key = degrees ? "machine.jog_step_deg" : "machine.jog_step_mm";
  ImGui::Separator();
  ImGui::Text("Jog step");
  for (double size : profile->jog.step_sizes) {
    ImGui::SameLine();
    char label[32];
    std::snprintf(label, sizeof(label), "%g##step%g", size, size);
    const bool current = std::abs(size - step) < 1e-9;
    if (current) ImGui::PushStyleColor(ImGuiCol_Button, ImGui::GetStyleColorVec4(ImGuiCol_ButtonActive));
    if (ImGui::SmallButton(label)) {
      char value[32];
      std::snprintf(value, sizeof(value), "%g", size);
      context.actions.Post(actions::SetSetting{step_key, value});
    }
    if (current) ImGui::PopStyleColor();
  }
  ImGui::SameLine();
  ImGui::TextDisabled("%s   hold << >> to jog continuously", degrees ? "deg" : "mm");
  for (const AxisView& axis : view.axes) {
    ImGui::PushID(axis.letter);
    ImGui::AlignTextToFramePadding();
    ImGui::Text("%c", axis.letter);
    ImGui::SameLine();
    // Hold-to-jog: starts when pressed, stops when released (the client's dead-man also stops
    // it if this UI stops confirming).
    ImGui::Button("<<");
    if (ImGui::IsItemActivated()) context.actions.Post(actions::JogStart{Axis(axis.letter), -1.0, view.name});
    if (ImGui::IsItemDeactivated()) context.actions.Post(actions::JogStop{view.name});
    ImGui::SameLine();
    if (ImGui::Button("-")) context.actions.Post(actions::JogStep{Axis(axis.letter), -step, view.name});
    ImGui::SameLine();
    if (ImGui::Button("+")) context.actions.Post(actions::JogStep{Axis(axis.letter), step, view.name});
    ImGui::SameLine();
    ImGui::Button(">>");
    if (ImGui::IsItemActivated()) context.actions.Post(actions::JogStart{Axis(axis.letter), 1.0, view.name});
    if (ImGui::IsItemDeactivated()) context.actions.Post(actions::JogStop{view.name});
    if (&axis != &view.axes.back() && (&axis - &view.axes.front()) % 3 != 2) ImGui::SameLine(0.0f, 24.0f);
    ImGui::PopID();
  }
}

void MachinePanel::DrawEndEffector(PanelContext& context) {
  const robot::EndEffectorProfile& effector = *context.state.rig.profile->end_effector;
  ImGui::Text("%s on %s", effector.kind.c_str(), effector.controller.c_str());
  const ControllerView* view = context.state.rig.Find(effector.controller);
  ImGui::BeginDisabled(view == nullptr || !view->connected);
  ImGui::TextDisabled("Actions");
  for (const auto& [name, lines] : effector.actions) {
    if (ImGui::Button(name.c_str())) context.actions.Post(actions::EndEffector{name});
    if (ImGui::IsItemHovered()) {
      std::string text;
      for (const auto& line : lines) text += line + "\n";
      ImGui::SetTooltip("%s", text.c_str());
    }
    ImGui::SameLine();
  }
  ImGui::NewLine();
  if (!effector.sequences.empty()) {
    ImGui::TextDisabled("Sequences");
    for (const auto& [name, steps] : effector.sequences) {
      if (ImGui::Button(name.c_str())) context.actions.Post(actions::EndEffector{name});
      ImGui::SameLine();
    }
    ImGui::NewLine();
  }
  ImGui::EndDisabled();
}

}  // namespace anthesis::gui
