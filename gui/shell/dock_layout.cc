#include "gui/shell/dock_layout.h"

#include <algorithm>

#include <imgui.h>

namespace anthesis::gui {

namespace {

constexpr float kGap = 5.0f;  // splitter thickness in pixels (scaled by the style)

bool AreaHasPanels(const AppState& state, const std::vector<std::unique_ptr<Panel>>& panels, DockArea area) {
  for (const auto& panel : panels) {
    auto it = state.panels.find(panel->info().id);
    if (it != state.panels.end() && it->second.visible && it->second.area == area) return true;
  }
  return false;
}

nlohmann::json RectJson(const ScreenRect& r) { return {r.x, r.y, r.w, r.h}; }

}  // namespace

void DockLayout::Draw(PanelContext& context, const std::vector<std::unique_ptr<Panel>>& panels,
                      float top, float bottom) {
  const AppState& state = context.state;
  const ImGuiViewport* viewport = ImGui::GetMainViewport();
  const float gap = kGap * context.fonts.scale;
  const float x0 = viewport->Pos.x;
  const float y0 = viewport->Pos.y + top;
  const float width = viewport->Size.x;
  const float height = std::max(50.0f, viewport->Size.y - top - bottom);

  const bool left = AreaHasPanels(state, panels, DockArea::kLeft);
  const bool right = AreaHasPanels(state, panels, DockArea::kRight);
  const bool bottom_left = AreaHasPanels(state, panels, DockArea::kBottomLeft);
  const bool bottom_right = AreaHasPanels(state, panels, DockArea::kBottomRight);
  const bool upper_row = left || right;
  const bool lower_row = bottom_left || bottom_right;

  float upper_h = height;
  if (upper_row && lower_row) upper_h = std::round(height * static_cast<float>(state.layout.top_fraction));
  const float lower_y = upper_row ? y0 + upper_h + (lower_row ? gap : 0.0f) : y0;
  const float lower_h = upper_row ? height - upper_h - gap : height;
  const float split_x = std::round(width * static_cast<float>(state.layout.left_fraction));

  auto row = [&](DockArea a, DockArea b, bool has_a, bool has_b, float y, float h) {
    if (has_a && has_b) {
      DrawArea(context, panels, a, {x0, y, split_x, h});
      DrawArea(context, panels, b, {x0 + split_x + gap, y, width - split_x - gap, h});
      DrawSplitter(context, a == DockArea::kLeft ? "##split_upper" : "##split_lower",
                   {x0 + split_x, y, gap, h}, true, x0, width);
    } else if (has_a) {
      DrawArea(context, panels, a, {x0, y, width, h});
    } else if (has_b) {
      DrawArea(context, panels, b, {x0, y, width, h});
    }
  };
  if (upper_row) row(DockArea::kLeft, DockArea::kRight, left, right, y0, upper_h);
  if (lower_row) row(DockArea::kBottomLeft, DockArea::kBottomRight, bottom_left, bottom_right, lower_y, lower_h);
  if (upper_row && lower_row) {
    DrawSplitter(context, "##split_rows", {x0, y0 + upper_h, width, gap}, false, y0, height);
  }
}

void DockLayout::DrawSplitter(PanelContext& context, const char* id, const ScreenRect& rect, bool vertical,
                              float origin, float extent) {
  ImGui::SetNextWindowPos(ImVec2(rect.x, rect.y));
  ImGui::SetNextWindowSize(ImVec2(rect.w, rect.h));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowBorderSize, 0.0f);
  ImGui::PushStyleVar(ImGuiStyleVar_WindowMinSize, ImVec2(1, 1));
  ImGui::Begin(id, nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoBackground | ImGuiWindowFlags_NoFocusOnAppearing);
  ImGui::InvisibleButton("##handle", ImVec2(rect.w, rect.h));
  const bool hovered = ImGui::IsItemHovered();
  const bool active = ImGui::IsItemActive();
  if (hovered || active) {
    ImGui::SetMouseCursor(vertical ? ImGuiMouseCursor_ResizeEW : ImGuiMouseCursor_ResizeNS);
    ImGui::GetWindowDrawList()->AddRectFilled(ImVec2(rect.x, rect.y), ImVec2(rect.x + rect.w, rect.y + rect.h),
                                              ImGui::GetColorU32(ImGuiCol_SeparatorActive));
  }
  if (active && ImGui::IsMouseDragging(ImGuiMouseButton_Left, 0.0f)) {
    const ImVec2 mouse = ImGui::GetIO().MousePos;
    const float fraction = ((vertical ? mouse.x : mouse.y) - origin) / std::max(1.0f, extent);
    actions::SetLayout layout;
    if (vertical) {
      layout.left_fraction = std::clamp(static_cast<double>(fraction), 0.2, 0.8);
    } else {
      layout.top_fraction = std::clamp(static_cast<double>(fraction), 0.2, 0.9);
    }
    context.actions.Post(layout);
  }
  ImGui::End();
  ImGui::PopStyleVar(3);
}

void DockLayout::DrawArea(PanelContext& context, const std::vector<std::unique_ptr<Panel>>& panels,
                          DockArea area, const ScreenRect& rect) {
  const AppState& state = context.state;
  const std::string name = DockAreaName(area);
  context.ui["areas"][name] = RectJson(rect);
  ImGui::SetNextWindowPos(ImVec2(rect.x, rect.y));
  ImGui::SetNextWindowSize(ImVec2(rect.w, rect.h));
  ImGui::Begin(("##area_" + name).c_str(), nullptr,
               ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoMove |
                   ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoBringToFrontOnFocus | ImGuiWindowFlags_NoScrollbar |
                   ImGuiWindowFlags_NoScrollWithMouse);
  const auto front_it = state.layout.front_panel.find(area);
  const std::string wanted_front = front_it != state.layout.front_panel.end() ? front_it->second : "";
  const auto wanted_it = state.panels.find(wanted_front);
  const bool wanted_valid = wanted_it != state.panels.end() && wanted_it->second.visible &&
                            wanted_it->second.area == area;
  const bool programmatic_change = wanted_valid && wanted_front != shown_front_[area];
  std::string drawn;
  if (ImGui::BeginTabBar(("##tabs_" + name).c_str(), ImGuiTabBarFlags_Reorderable |
                                                        ImGuiTabBarFlags_FittingPolicyScroll)) {
    for (const auto& panel : panels) {
      const PanelInfo info = panel->info();
      const auto it = state.panels.find(info.id);
      if (it == state.panels.end() || !it->second.visible || it->second.area != area) continue;
      bool open = true;
      ImGuiTabItemFlags flags = ImGuiTabItemFlags_None;
      if (programmatic_change && info.id == wanted_front) flags |= ImGuiTabItemFlags_SetSelected;
      const std::string label = info.title + "###tab_" + info.id;
      const bool selected = ImGui::BeginTabItem(label.c_str(), &open, flags);
      if (ImGui::BeginPopupContextItem()) {
        ImGui::TextDisabled("Move %s to", info.title.c_str());
        for (DockArea target : kAllDockAreas) {
          if (target == area) continue;
          if (ImGui::MenuItem(DockAreaName(target))) {
            context.actions.Post(actions::MovePanel{info.id, DockAreaName(target)});
          }
        }
        if (ImGui::MenuItem("Hide")) context.actions.Post(actions::ShowPanel{info.id, false});
        ImGui::EndPopup();
      }
      if (!open) context.actions.Post(actions::ShowPanel{info.id, false});
      if (selected) {
        drawn = info.id;
        const ImVec2 pos = ImGui::GetCursorScreenPos();
        const ImVec2 avail = ImGui::GetContentRegionAvail();
        context.ui["panels"][info.id] = {{"area", name}, {"content_rect", {pos.x, pos.y, avail.x, avail.y}}};
        ImGui::BeginChild(("##content_" + info.id).c_str(), ImVec2(0, 0), false);
        panel->Draw(context);
        ImGui::EndChild();
        ImGui::EndTabItem();
      }
    }
    ImGui::EndTabBar();
  }
  ImGui::End();
  shown_front_[area] = drawn;
  // A tab the operator clicked becomes the area's front panel in the state (and the ini).
  if (!drawn.empty() && drawn != wanted_front && !programmatic_change) {
    context.actions.Post(actions::FocusPanel{drawn});
  }
}

}  // namespace anthesis::gui
