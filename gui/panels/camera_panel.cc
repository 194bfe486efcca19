#include "gui/panels/camera_panel.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include <imgui.h>

namespace anthesis::gui {

namespace {

void Toggle(PanelContext& context, const char* label, const char* key, bool value) {
  bool v = value;
  if (ImGui::Checkbox(label, &v)) context.actions.Post(actions::SetSetting{key, v ? "true" : "false"});
}

// Where an image of size (w, h) lands when fitted into `avail` keeping its aspect ratio.
struct Fit {
  ImVec2 origin;
  float scale = 1.0f;
  ImVec2 size;
};
Fit FitImage(int w, int h, ImVec2 origin, ImVec2 avail) {
  Fit fit;
  fit.scale = std::max(0.05f, std::min(avail.x / static_cast<float>(w), avail.y / static_cast<float>(h)));
  fit.size = ImVec2(w * fit.scale, h * fit.scale);
  fit.origin = ImVec2(origin.x + 0.5f * (avail.x - fit.size.x), origin.y);
  return fit;
}

ImVec2 ToScreen(const Fit& fit, double u, double v) {
  // Image pixel centres are at integer coordinates: (0, 0) is the centre of the first pixel.
  return ImVec2(fit.origin.x + static_cast<float>((u + 0.5) * fit.scale),
                fit.origin.y + static_cast<float>((v + 0.5) * fit.scale));
}

}  // namespace

PanelInfo CameraPanel::info() const { return {"camera", "Camera", DockArea::kLeft, true}; }

void CameraPanel::DrawToolbar(PanelContext& context) {
  const AppState& state = context.state;
  const Settings& s = state.settings;
  if (!source_text_initialised_) {
    source_text_ = state.camera.source.empty() ? s.camera_source : state.camera.source;
    source_text_initialised_ = true;
  }
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer), "%s", source_text_.c_str());
  ImGui::SetNextItemWidth(260.0f * context.fonts.scale);
  const bool entered = ImGui::InputText("##source", buffer, sizeof(buffer), ImGuiInputTextFlags_EnterReturnsTrue);
  source_text_ = buffer;
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("sim, sim:CAMERA, v4l2:/dev/video0, video:PATH or folder:PATH");
  ImGui::SameLine();
  if (ImGui::Button("Open") || entered) context.actions.Post(actions::OpenCamera{source_text_});
  ImGui::SameLine();
  const bool open = state.camera.stats.open;
  ImGui::BeginDisabled(!open);
  if (ImGui::Button(state.camera.stats.paused ? "Resume" : "Freeze")) {
    context.actions.Post(actions::PauseCamera{!state.camera.stats.paused});
  }
  ImGui::SameLine();
  ImGui::BeginDisabled(!state.camera.stats.paused);
  if (ImGui::Button("Step")) context.actions.Post(actions::StepCamera{});
  ImGui::EndDisabled();
  ImGui::SameLine();
  if (ImGui::Button("Close")) context.actions.Post(actions::CloseCamera{});
  ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::SetNextItemWidth(130.0f * context.fonts.scale);
  if (ImGui::BeginCombo("##species", s.species.c_str())) {
    for (const char* species : {"cantaloupe", "chrysanthemum"}) {
      if (ImGui::Selectable(species, s.species == species)) {
        context.actions.Post(actions::SetSetting{"camera.species", species});
      }
    }
    ImGui::EndCombo();
  }
  ImGui::SameLine();
  Toggle(context, "Detect", "camera.detection", s.detection_enabled);

  Toggle(context, "Mask", "camera.show_mask", s.show_mask);
  ImGui::SameLine();
  Toggle(context, "Contours", "camera.show_contours", s.show_contours);
  ImGui::SameLine();
  Toggle(context, "Ellipses", "camera.show_ellipses", s.show_ellipses);
  ImGui::SameLine();
  Toggle(context, "Pistils", "camera.show_pistils", s.show_pistils);
  ImGui::SameLine();
  Toggle(context, "Arrows", "camera.show_arrows", s.show_arrows);
  ImGui::SameLine();
  Toggle(context, "Stamens", "camera.show_stamens", s.show_stamens);
  ImGui::SameLine();
  Toggle(context, "Ids", "camera.show_ids", s.show_ids);
  ImGui::SameLine();
  Toggle(context, "Scores", "camera.show_scores", s.show_scores);
  ImGui::SameLine();
  Toggle(context, "Depth", "camera.show_depth", s.show_depth);
}

void CameraPanel::DrawFlowerTable(PanelContext& context) {
  const AppState& state = context.state;
  const auto& latest = state.camera.latest;
  if (!latest || !latest->detections || latest->detections->flowers.empty()) return;
  const auto& flowers = latest->detections->flowers;
  const float height = std::min(ImGui::GetContentRegionAvail().y, ImGui::GetTextLineHeightWithSpacing() * 6.5f);
  if (!ImGui::BeginTable("##flowers", 7,
                         ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_BordersInnerV |
                             ImGuiTableFlags_SizingStretchProp,
                         ImVec2(0, height))) {
    return;
  }
  ImGui::TableSetupScrollFreeze(0, 1);
  for (const char* column : {"id", "score", "pistil A (px)", "centre B (px)", "orientation", "tilt", "area"}) {
    ImGui::TableSetupColumn(column);
  }
  ImGui::TableHeadersRow();
  for (const auto& f : flowers) {
    ImGui::TableNextRow();
    ImGui::TableSetColumnIndex(0);
    char label[32];
    std::snprintf(label, sizeof(label), "#%d", f.id);
    if (ImGui::Selectable(label, state.selection.flower_id == f.id, ImGuiSelectableFlags_SpanAllColumns)) {
      context.actions.Post(actions::SelectFlower{state.selection.flower_id == f.id ? -1 : f.id});
    }
    ImGui::TableSetColumnIndex(1);
    ImGui::Text("%.2f", f.score);
    ImGui::TableSetColumnIndex(2);
    if (f.pistil_found) {
      ImGui::Text("%.1f, %.1f", f.pistil.x, f.pistil.y);
    } else {
      ImGui::TextDisabled("not found");
    }
    ImGui::TableSetColumnIndex(3);
    ImGui::Text("%.1f, %.1f", f.ellipse.centre.x, f.ellipse.centre.y);
    ImGui::TableSetColumnIndex(4);
    if (std::isfinite(f.orientation_deg)) {
      ImGui::Text("%.1f deg", f.orientation_deg);
    } else {
      ImGui::TextDisabled("-");
    }
    ImGui::TableSetColumnIndex(5);
    ImGui::Text("%.1f deg", f.tilt_deg);
    ImGui::TableSetColumnIndex(6);
    ImGui::Text("%d px", f.area_px);
  }
  ImGui::EndTable();
}

void CameraPanel::Draw(PanelContext& context) {
  const AppState& state = context.state;
  const Settings& s = state.settings;
  DrawToolbar(context);

  const CameraStats& stats = state.camera.stats;
  const auto& latest = state.camera.latest;
  if (!stats.error.empty()) {
    ImGui::TextColored(ImVec4(1.0f, 0.45f, 0.4f, 1.0f), "%s", stats.error.c_str());
  } else if (!stats.open && !latest) {
    ImGui::TextDisabled("No camera open. Choose a source and press Open.");
  }
  if (latest) {
    const int flowers = latest->detections ? static_cast<int>(latest->detections->flowers.size()) : 0;
    ImGui::Text("%s  %dx%d  camera %.1f fps  detection %.1f fps (%.1f ms)  %d flower%s  dropped %lld",
                stats.description.c_str(), latest->frame.image.cols, latest->frame.image.rows, stats.capture_fps,
                stats.detect_fps, latest->detect_ms, flowers, flowers == 1 ? "" : "s",
                static_cast<long long>(stats.frames_dropped));
    if (!latest->detection_error.empty()) {
      ImGui::TextColored(ImVec4(1.0f, 0.7f, 0.3f, 1.0f), "detection: %s", latest->detection_error.c_str());
    }
  }
  nlohmann::json& ui = context.ui["camera"];
  if (!latest || latest->overlay_bgr.empty()) return;

  if (latest->sequence != uploaded_sequence_) {
    frame_texture_.Upload(latest->overlay_bgr);
    uploaded_sequence_ = latest->sequence;
  }
  const bool has_table = latest->detections && !latest->detections->flowers.empty();
  ImVec2 avail = ImGui::GetContentRegionAvail();
  if (has_table) avail.y -= ImGui::GetTextLineHeightWithSpacing() * 6.5f + ImGui::GetStyle().ItemSpacing.y;
  const bool depth_shown = s.show_depth && depth_texture_.valid();
  ImVec2 image_area = depth_shown ? ImVec2(0.5f * avail.x - 4.0f, avail.y) : avail;
  image_area.y = std::max(image_area.y, 40.0f);
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  const Fit fit = FitImage(frame_texture_.width(), frame_texture_.height(), origin, image_area);
  ImGui::SetCursorScreenPos(fit.origin);
  ImGui::Image(frame_texture_.imgui_id(), fit.size);
  const bool hovered = ImGui::IsItemHovered();
  ImDrawList* draw = ImGui::GetWindowDrawList();
  ui["image_rect"] = {fit.origin.x, fit.origin.y, fit.size.x, fit.size.y};
  ui["image_scale"] = fit.scale;
  ui["texture_sequence"] = uploaded_sequence_;

  // Ids and scores as text at screen resolution, the selected flower outlined.
  if (latest->detections) {
    draw->PushClipRect(fit.origin, ImVec2(fit.origin.x + fit.size.x, fit.origin.y + fit.size.y), true);
    for (const auto& f : latest->detections->flowers) {
      const bool selected = state.selection.flower_id == f.id;
      const ImVec2 top_left = ToScreen(fit, f.bbox.x - 0.5, f.bbox.y - 0.5);
      const ImVec2 bottom_right = ToScreen(fit, f.bbox.x + f.bbox.width - 0.5, f.bbox.y + f.bbox.height - 0.5);
      if (selected) {
        draw->AddRect(ImVec2(top_left.x - 3, top_left.y - 3), ImVec2(bottom_right.x + 3, bottom_right.y + 3),
                      IM_COL32(255, 216, 38, 255), 3.0f, 0, 3.0f);
      }
      char label[48] = "";
      if (s.show_ids && s.show_scores) {
        std::snprintf(label, sizeof(label), "#%d %.2f", f.id, f.score);
      } else if (s.show_ids) {
        std::snprintf(label, sizeof(label), "#%d", f.id);
      } else if (s.show_scores) {
        std::snprintf(label, sizeof(label), "%.2f", f.score);
      }
      if (label[0] != '\0') {
        const ImVec2 at(top_left.x, top_left.y - ImGui::GetTextLineHeight() - 1.0f);
        const ImVec2 size = ImGui::CalcTextSize(label);
        draw->AddRectFilled(at, ImVec2(at.x + size.x + 4, at.y + size.y), IM_COL32(0, 0, 0, 170), 2.0f);
        draw->AddText(ImVec2(at.x + 2, at.y), selected ? IM_COL32(255, 216, 38, 255) : IM_COL32(255, 255, 255, 255),
                      label);
      }
    }
    draw->PopClipRect();
  }

  // A click selects the flower under the cursor (or clears the selection), everywhere.
  if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
    const ImVec2 mouse = ImGui::GetIO().MousePos;
    const double u = (mouse.x - fit.origin.x) / fit.scale - 0.5;
    const double v = (mouse.y - fit.origin.y) / fit.scale - 0.5;
    context.actions.Post(actions::SelectFlowerAt{u, v});
  }
  if (hovered) {
    const ImVec2 mouse = ImGui::GetIO().MousePos;
    const int u = static_cast<int>((mouse.x - fit.origin.x) / fit.scale);
    const int v = static_cast<int>((mouse.y - fit.origin.y) / fit.scale);
    if (u >= 0 && v >= 0 && u < latest->frame.image.cols && v < latest->frame.image.rows) {
      const cv::Vec3b bgr = latest->frame.image.at<cv::Vec3b>(v, u);
      ImGui::SetTooltip("(%d, %d)  RGB %d %d %d", u, v, bgr[2], bgr[1], bgr[0]);
    }
  }

  if (depth_shown) {
    const Fit depth_fit =
        FitImage(depth_texture_.width(), depth_texture_.height(), ImVec2(origin.x + image_area.x + 8.0f, origin.y),
                 image_area);
    ImGui::SetCursorScreenPos(depth_fit.origin);
    ImGui::Image(depth_texture_.imgui_id(), depth_fit.size);
    ui["depth_rect"] = {depth_fit.origin.x, depth_fit.origin.y, depth_fit.size.x, depth_fit.size.y};
  }
  ImGui::SetCursorScreenPos(ImVec2(origin.x, origin.y + image_area.y + ImGui::GetStyle().ItemSpacing.y));
  DrawFlowerTable(context);
}

}  // namespace anthesis::gui
