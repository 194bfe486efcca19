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
  // The field follows a source opened elsewhere (a script, the wizard) and otherwise keeps
  // what the operator typed.
  if (!source_text_initialised_ || state.camera.source != opened_source_) {
    source_text_ = state.camera.source.empty() ? s.camera_source : state.camera.source;
    opened_source_ = state.camera.source;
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
  const bool pair_busy = state.pair.phase != "idle" && state.pair.phase != "done" && state.pair.phase != "failed";
  ImGui::BeginDisabled(!open || pair_busy);
  if (ImGui::Button("Depth")) context.actions.Post(actions::CapturePair{});
  ImGui::EndDisabled();
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled)) {
    ImGui::SetTooltip("Take a view pair (the second camera, or a gantry move of the baseline) and locate the flowers in 3D");
  }
  if (pair_busy) {
    ImGui::SameLine();
    ImGui::ProgressBar(static_cast<float>(state.pair.fraction), ImVec2(140.0f * context.fonts.scale, 0),
                       state.pair.phase.c_str());
  }

  // The layer toggles wrap onto the next line when the panel is narrow.
  const struct {
    const char* label;
    const char* key;
    bool value;
  } toggles[] = {{"Detect", "camera.detection", s.detection_enabled}, {"Mask", "camera.show_mask", s.show_mask},
                 {"Contours", "camera.show_contours", s.show_contours},
                 {"Ellipses", "camera.show_ellipses", s.show_ellipses},
                 {"Pistils", "camera.show_pistils", s.show_pistils}, {"Arrows", "camera.show_arrows", s.show_arrows},
                 {"Stamens", "camera.show_stamens", s.show_stamens}, {"Ids", "camera.show_ids", s.show_ids},
                 {"Scores", "camera.show_scores", s.show_scores}, {"Depth view", "camera.show_depth", s.show_depth}};
  const float right_edge = ImGui::GetWindowPos().x + ImGui::GetWindowContentRegionMax().x;
  for (size_t i = 0; i < std::size(toggles); ++i) {
    if (i > 0) {
      const float width = ImGui::GetFrameHeight() + ImGui::GetStyle().ItemInnerSpacing.x +
                          ImGui::CalcTextSize(toggles[i].label).x;
      ImGui::SameLine();
      if (ImGui::GetCursorScreenPos().x + width > right_edge) ImGui::NewLine();
    }
    Toggle(context, toggles[i].label, toggles[i].key, toggles[i].value);
  }
}

void CameraPanel::DrawFlowerTable(PanelContext& context) {
  const AppState& state = context.state;
  const auto& latest = state.camera.latest;
  if (!latest || !latest->detections || latest->detections->flowers.empty()) return;
  const auto& flowers = latest->detections->flowers;
  const float height = std::min(ImGui::GetContentRegionAvail().y,
                                ImGui::GetTextLineHeightWithSpacing() * std::min<float>(5.5f, flowers.size() + 1.5f));
  if (!ImGui::BeginTable("##flowers", 6,
                         ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_BordersInnerV |
                             ImGuiTableFlags_SizingStretchProp,
                         ImVec2(0, height))) {
    return;
  }
  ImGui::TableSetupScrollFreeze(0, 1);
  for (const char* column : {"id", "score", "pistil A", "centre B", "orient.", "tilt"}) {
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
      ImGui::Text("%.0f, %.0f", f.pistil.x, f.pistil.y);
    } else {
      ImGui::TextDisabled("not found");
    }
    ImGui::TableSetColumnIndex(3);
    ImGui::Text("%.0f, %.0f", f.ellipse.centre.x, f.ellipse.centre.y);
    ImGui::TableSetColumnIndex(4);
    if (std::isfinite(f.orientation_deg)) {
      ImGui::Text("%.0f", f.orientation_deg);
    } else {
      ImGui::TextDisabled("-");
    }
    ImGui::TableSetColumnIndex(5);
    ImGui::Text("%.0f", f.tilt_deg);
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
    ImGui::Text("%dx%d  camera %.1f fps  detection %.1f fps (%.0f ms)  %d flower%s%s", latest->frame.image.cols,
                latest->frame.image.rows, stats.capture_fps, stats.detect_fps, latest->detect_ms, flowers,
                flowers == 1 ? "" : "s", stats.paused ? "  frozen" : stats.stalled ? "  no frames" : "");
    if (ImGui::IsItemHovered()) {
      ImGui::SetTooltip("%s\nframes: %lld captured, %lld processed, %lld dropped, %lld timeouts, %lld unreadable",
                        stats.description.c_str(), static_cast<long long>(stats.frames_captured),
                        static_cast<long long>(stats.frames_processed), static_cast<long long>(stats.frames_dropped),
                        static_cast<long long>(stats.timeouts), static_cast<long long>(stats.unreadable));
    }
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
  if (static_cast<int64_t>(state.pair.revision) != uploaded_depth_revision_ && !state.pair.depth_bgr.empty()) {
    depth_texture_.Upload(state.pair.depth_bgr);
    uploaded_depth_revision_ = static_cast<int64_t>(state.pair.revision);
  }
  const bool has_table = latest->detections && !latest->detections->flowers.empty();
  const float table_rows = std::min<float>(5.5f, has_table ? latest->detections->flowers.size() + 1.5f : 0.0f);
  const float table_height = has_table ? ImGui::GetTextLineHeightWithSpacing() * table_rows + ImGui::GetStyle().ItemSpacing.y : 0.0f;
  ImVec2 avail = ImGui::GetContentRegionAvail();
  // The flower table goes beside the frame when the panel is wide enough, else below it.
  const float side_table_width = 330.0f * context.fonts.scale;
  const float frame_aspect = static_cast<float>(frame_texture_.width()) / std::max(1, frame_texture_.height());
  const bool table_beside = has_table && avail.x - avail.y * frame_aspect > side_table_width;
  if (has_table && !table_beside) avail.y -= table_height;
  if (table_beside) avail.x -= side_table_width;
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
  if (table_beside) {
    ImGui::SetCursorScreenPos(ImVec2(origin.x + avail.x + 8.0f, origin.y));
    ImGui::BeginChild("##flower_side", ImVec2(side_table_width - 8.0f, image_area.y));
    DrawFlowerTable(context);
    ImGui::EndChild();
  } else {
    ImGui::SetCursorScreenPos(ImVec2(origin.x, origin.y + image_area.y + ImGui::GetStyle().ItemSpacing.y));
    DrawFlowerTable(context);
  }
}

}  // namespace anthesis::gui
