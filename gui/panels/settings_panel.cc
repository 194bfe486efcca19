#include "gui/panels/settings_panel.h"

#include <cstring>

#include <imgui.h>

namespace anthesis::gui {

PanelInfo SettingsPanel::info() const { return {"settings", "Settings", DockArea::kBottomRight, true}; }

void SettingsPanel::Draw(PanelContext& context) {
  const AppState& state = context.state;
  if (state.config_dir.empty()) {
    ImGui::TextDisabled("Settings are not saved in this session.");
  } else {
    ImGui::TextDisabled("Saved to %s/anthesis.ini on exit.", state.config_dir.c_str());
    ImGui::SameLine();
    if (ImGui::SmallButton("Save now")) context.actions.Post(actions::SaveSettings{});
  }
  ImGui::SameLine();
  if (ImGui::SmallButton("Reset layout")) context.actions.Post(actions::ResetLayout{});
  if (!ImGui::BeginTable("##settings", 2,
                         ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_ScrollY |
                             ImGuiTableFlags_Resizable)) {
    return;
  }
  ImGui::TableSetupScrollFreeze(0, 1);
  ImGui::TableSetupColumn("Setting", ImGuiTableColumnFlags_WidthStretch, 0.45f);
  ImGui::TableSetupColumn("Value", ImGuiTableColumnFlags_WidthStretch, 0.55f);
  ImGui::TableHeadersRow();
  for (const SettingField& field : SettingFields()) {
    ImGui::TableNextRow();
    ImGui::TableSetColumnIndex(0);
    ImGui::TextUnformatted(field.key.c_str());
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", field.help.c_str());
    ImGui::TableSetColumnIndex(1);
    ImGui::PushID(field.key.c_str());
    ImGui::SetNextItemWidth(-1);
    const std::string current = *GetSetting(state.settings, field.key);
    if (std::holds_alternative<bool Settings::*>(field.member)) {
      bool value = current == "true";
      if (ImGui::Checkbox("##v", &value)) {
        context.actions.Post(actions::SetSetting{field.key, value ? "true" : "false"});
      }
    } else if (!field.choices.empty()) {
      if (ImGui::BeginCombo("##v", current.c_str())) {
        for (const auto& choice : field.choices) {
          if (ImGui::Selectable(choice.c_str(), choice == current)) {
            context.actions.Post(actions::SetSetting{field.key, choice});
          }
        }
        ImGui::EndCombo();
      }
    } else {
      // Free text and numbers: edited locally, applied on Enter or when the field loses focus.
      auto it = editing_.find(field.key);
      std::string& text = it != editing_.end() ? it->second : (editing_[field.key] = current);
      char buffer[512];
      std::strncpy(buffer, text.c_str(), sizeof(buffer) - 1);
      buffer[sizeof(buffer) - 1] = '\0';
      ImGui::InputText("##v", buffer, sizeof(buffer));
      text = buffer;
      if (ImGui::IsItemDeactivatedAfterEdit()) {
        context.actions.Post(actions::SetSetting{field.key, text});
        editing_.erase(field.key);
      } else if (!ImGui::IsItemActive()) {
        editing_[field.key] = current;  // follow changes made elsewhere
      }
    }
    ImGui::PopID();
  }
  ImGui::EndTable();
}

}  // namespace anthesis::gui
