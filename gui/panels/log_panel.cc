#include "gui/panels/log_panel.h"

#include <imgui.h>

namespace anthesis::gui {

PanelInfo LogPanel::info() const { return {"log", "Log", DockArea::kBottomRight, true}; }

void LogPanel::Draw(PanelContext& context) {
  const AppState& state = context.state;
  ImGui::Checkbox("Info", &show_info_);
  ImGui::SameLine();
  ImGui::Checkbox("Warnings", &show_warnings_);
  ImGui::SameLine();
  ImGui::Checkbox("Errors", &show_errors_);
  ImGui::SameLine();
  ImGui::Checkbox("Follow", &follow_);
  ImGui::SameLine();
  if (ImGui::SmallButton("Dismiss toasts")) context.actions.Post(actions::DismissToasts{});
  ImGui::Separator();
  ImGui::BeginChild("##log_lines", ImVec2(0, 0), false, ImGuiWindowFlags_HorizontalScrollbar);
  if (context.fonts.mono) ImGui::PushFont(context.fonts.mono);
  int shown = 0;
  for (const Notice& n : state.log) {
    if ((n.severity == Severity::kInfo && !show_info_) ||
        (n.severity == Severity::kWarning && !show_warnings_) ||
        (n.severity == Severity::kError && !show_errors_)) {
      continue;
    }
    const ImVec4 colour = n.severity == Severity::kError     ? ImVec4(1.0f, 0.45f, 0.40f, 1.0f)
                          : n.severity == Severity::kWarning ? ImVec4(1.0f, 0.80f, 0.35f, 1.0f)
                                                             : ImVec4(0.80f, 0.85f, 0.85f, 1.0f);
    ImGui::TextColored(colour, "%8.2f  %-7s %s", n.time_s, SeverityName(n.severity), n.text.c_str());
    ++shown;
  }
  if (context.fonts.mono) ImGui::PopFont();
  const uint64_t newest = state.log.empty() ? 0 : state.log.back().id;
  if (follow_ && newest != last_seen_id_) ImGui::SetScrollHereY(1.0f);
  last_seen_id_ = newest;
  ImGui::EndChild();
  context.ui["log"]["shown_lines"] = shown;
}

}  // namespace anthesis::gui
