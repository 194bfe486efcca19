#include "gui/panels/calibration_panel.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <Eigen/Geometry>
#include <imgui.h>

namespace anthesis::gui {

namespace {

const char* kModels[] = {"pinhole5", "pinhole8", "fisheye"};

// The "board" and "RMS px" cells of a capture table row.
void BoardCells(bool board_found, const std::string& note, double rms_px) {
  ImGui::TableNextColumn();
  ImGui::TextUnformatted(board_found ? "found" : note.c_str());
  ImGui::TableNextColumn();
  if (std::isfinite(rms_px)) {
    ImGui::Text("%.3f", rms_px);
  } else {
    ImGui::TextDisabled("-");
  }
}

// An image fitted into (w, h) keeping its aspect ratio; returns its screen rect.
nlohmann::json FittedImage(const Texture& texture, float max_w, float max_h) {
  const float scale = std::max(0.05f, std::min(max_w / texture.width(), max_h / texture.height()));
  const ImVec2 size(texture.width() * scale, texture.height() * scale);
  const ImVec2 at = ImGui::GetCursorScreenPos();
  ImGui::Image(texture.imgui_id(), size);
  return {at.x, at.y, size.x, size.y};
}

}  // namespace

PanelInfo CalibrationPanel::info() const { return {"calibration", "Calibration", DockArea::kRight, true}; }

void CalibrationPanel::Draw(PanelContext& context) {
  DrawSetup(context);
  if (!context.state.calibration.active) {
    ImGui::TextWrapped(
        "Open a camera on the Camera panel (\"board\" shows a simulated printed board), choose the board and the lens "
        "model, then Start. Hold the board still in varied poses: far and near, tilted, in every part of the image. "
        "Stereo: a side-by-side camera (\"stereoboard\": the rig's stereo pair), both cameras must see the whole board.");
    ImGui::Separator();
    DrawRigStep(context);
    DrawHandEyeStep(context);
    return;
  }
  ImGui::Separator();
  DrawLive(context);
  ImGui::Separator();
  // Views and report side by side once there is a report (the effect of a removal is read
  // against the numbers beside it).
  if (context.state.calibration.report && ImGui::BeginTable("##views_report", 2, ImGuiTableFlags_SizingStretchSame)) {
    ImGui::TableNextColumn();
    DrawViews(context);
    ImGui::TableNextColumn();
    DrawReport(context);
    ImGui::EndTable();
  } else {
    DrawViews(context);
    DrawReport(context);
  }
  ImGui::Separator();
  DrawRigStep(context);
  DrawHandEyeStep(context);
}

void CalibrationPanel::DrawHandEyeStep(PanelContext& context) {
  const HandEyeView& he = context.state.calibration_handeye;
  nlohmann::json& ui = context.ui["calibration"];
  const float scale = context.fonts.scale;
  if (!context.state.rig.profile || !context.state.rig.profile->arm) return;
  if (!ImGui::CollapsingHeader("Hand-eye (camera to arm)", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const ImVec2 top = ImGui::GetCursorScreenPos();
  ImGui::TextWrapped(
      "Clamp the board on the flange (\"armboard\" on the simulated rig), home the arm and move it so the camera sees the "
      "whole board; Run plans poses that keep it in view inside the joint and soft limits, drives the arm through them and "
      "solves where the camera is relative to the arm's base.");
  ImGui::BeginDisabled(he.running());
  ImGui::SetNextItemWidth(70.0f * scale);
  ImGui::InputInt("views", &hand_eye_views_);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(70.0f * scale);
  ImGui::InputFloat("deg", &hand_eye_angle_deg_, 0.0f, 0.0f, "%.0f");
  ImGui::SameLine();
  if (ImGui::Button("Run##handeye")) {
    context.actions.Post(actions::CalibHandEyeRun{hand_eye_views_, static_cast<double>(hand_eye_angle_deg_), 1800.0});
  }
  ImGui::EndDisabled();
  if (he.running()) {
    ImGui::SameLine();
    if (ImGui::Button("Cancel##handeye")) context.actions.Post(actions::CalibHandEyeCancel{});
    ImGui::SameLine();
    ImGui::ProgressBar(static_cast<float>(he.fraction), ImVec2(220.0f * scale, 0), he.stage.c_str());
  }
  if (he.phase == "failed" || he.phase == "cancelled") {
    ImGui::TextColored(ImVec4(1.0f, 0.5f, 0.4f, 1.0f), "%s: %s", he.phase.c_str(), he.error.c_str());
  }
  if (he.poses_deg.empty()) return;
  ImGui::Text("camera %s (%s), %d of %zu poses visited, %zu candidates left out", he.camera.c_str(), he.setup.c_str(), he.visited,
              he.poses_deg.size(), he.rejected.size());
  if (!he.rejected.empty() && ImGui::IsItemHovered()) {
    std::string all;
    for (const auto& r : he.rejected) all += r + "\n";
    ImGui::SetTooltip("%s", all.c_str());
  }
  if (!he.last_view_bgr.empty()) {
    if (hand_eye_revision_ != he.revision) {
      hand_eye_texture_.Upload(he.last_view_bgr);
      hand_eye_revision_ = he.revision;
    }
    ui["handeye_view_rect"] = FittedImage(hand_eye_texture_, std::min(240.0f * scale, ImGui::GetContentRegionAvail().x * 0.45f), 180.0f * scale);
    ImGui::SameLine();
  }
  ImGui::BeginGroup();
  if (he.result) {
    const calibration::HandEyeCalibration& h = *he.result;
    ImGui::Text("RMS %.3f px after refinement; cv::calibrateHandEye (%s) %.3f px", h.rms_px, h.opencv_method.c_str(), h.opencv_rms_px);
    ImGui::TextColored(ImVec4(0.5f, 0.9f, 0.6f, 1.0f), "base_from_camera:");
    for (const calibration::ParameterEstimate& p : h.camera_mount_parameters) {
      ImGui::Text("  %-6s %10.3f +- %.3f", p.name.c_str(), p.value, p.std_dev);
    }
    const Eigen::Vector3d b = h.board_mount.translation;
    ImGui::Text("board on the flange at %.1f %.1f %.1f mm", b.x(), b.y(), b.z());
    if (he.mount_from_camera) {
      const Eigen::Vector3d t = he.mount_from_camera->translation;
      ImGui::Text("%s: %.2f %.2f %.2f mm", he.mount_key.c_str(), t.x(), t.y(), t.z());
    }
    if (he.sim_base_from_camera) {
      const Rigid3 error = he.sim_base_from_camera->Inverse() * h.camera_mount;
      ImGui::TextDisabled("simulated rig's truth: %.2f mm, %.3f deg off", error.translation.norm(),
                          Eigen::AngleAxisd(error.rotation).angle() * 180.0 / M_PI);
    }
  }
  if (!he.views.empty() && ImGui::BeginTable("##handeye_views", 3, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV)) {
    ImGui::TableSetupColumn("pose");
    ImGui::TableSetupColumn("board");
    ImGui::TableSetupColumn("RMS px");
    ImGui::TableHeadersRow();
    for (size_t i = 0; i < he.views.size(); ++i) {
      const HandEyeCaptureView& v = he.views[i];
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::Text("%zu", i + 1);
      BoardCells(v.board_found, v.note, v.rms_px);
    }
    ImGui::EndTable();
  }
  if (he.result) {
    ImGui::SetNextItemWidth(220.0f * scale);
    ImGui::InputText("##handeye_save_path", hand_eye_save_path_, sizeof(hand_eye_save_path_));
    ImGui::SameLine();
    if (ImGui::Button("Save JSON##handeye")) context.actions.Post(actions::CalibHandEyeSave{hand_eye_save_path_});
    for (const auto& f : he.saved) ImGui::TextDisabled("saved %s", f.c_str());
  }
  ImGui::EndGroup();
  const ImVec2 bottom = ImGui::GetCursorScreenPos();
  ui["handeye_rect"] = {top.x, top.y, ImGui::GetContentRegionAvail().x, bottom.y - top.y};
}

void CalibrationPanel::DrawRigStep(PanelContext& context) {
  const RigCalibrationView& rig = context.state.calibration_rig;
  nlohmann::json& ui = context.ui["calibration"];
  const float scale = context.fonts.scale;
  if (!ImGui::CollapsingHeader("Camera to rig", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const ImVec2 top = ImGui::GetCursorScreenPos();
  ImGui::TextWrapped(
      "Show the rig board (\"rigboard\" on the simulated rig) and home the gantry; Run drives the gantry through the "
      "corners of a box around where it stands and solves the camera's rotation to the gantry axes and the travel per "
      "commanded mm.");
  ImGui::BeginDisabled(rig.running());
  ImGui::SetNextItemWidth(80.0f * scale);
  ImGui::InputFloat("step mm", &rig_step_mm_, 0.0f, 0.0f, "%.0f");
  ImGui::SameLine();
  if (ImGui::Button("Run")) context.actions.Post(actions::CalibRigRun{static_cast<double>(rig_step_mm_), 1500.0});
  ImGui::EndDisabled();
  if (rig.running()) {
    ImGui::SameLine();
    if (ImGui::Button("Cancel##rig")) context.actions.Post(actions::CalibRigCancel{});
    ImGui::SameLine();
    ImGui::ProgressBar(static_cast<float>(rig.fraction), ImVec2(220.0f * scale, 0), rig.stage.c_str());
  }
  if (rig.phase == "failed" || rig.phase == "cancelled") {
    ImGui::TextColored(ImVec4(1.0f, 0.5f, 0.4f, 1.0f), "%s: %s", rig.phase.c_str(), rig.error.c_str());
  }
  DrawBoardOrigin(context);
  if (rig.poses.empty()) return;
  ImGui::Text("camera %s (%s), intrinsics from the %s; %d of %zu poses visited", rig.camera.c_str(),
              rig.board_on_carriage ? "fixed, board on the carriage" : "on the carriage, board fixed",
              rig.intrinsics_from.c_str(), rig.visited, rig.poses.size());
  if (!rig.last_view_bgr.empty()) {
    if (rig_view_revision_ != rig.revision) {
      rig_view_texture_.Upload(rig.last_view_bgr);
      rig_view_revision_ = rig.revision;
    }
    ui["rig_view_rect"] = FittedImage(rig_view_texture_, std::min(240.0f * scale, ImGui::GetContentRegionAvail().x * 0.45f),
                                      180.0f * scale);
    ImGui::SameLine();
  }
  ImGui::BeginGroup();
  if (rig.result) {
    const calibration::GantryCalibration& g = *rig.result;
    const Eigen::Vector3d r = RotationVectorDeg(g.camera_from_gantry);
    ImGui::Text("RMS %.3f px, straight-line fit %.3f mm", g.rms_px, g.linear_fit_rms_mm);
    ImGui::Text("camera_from_gantry (deg) %.3f %.3f %.3f", r.x(), r.y(), r.z());
    ImGui::Text("  +- %.3f %.3f %.3f", g.rotation_std_deg.x(), g.rotation_std_deg.y(), g.rotation_std_deg.z());
    const char* axes = "XYZ";
    for (int a = 0; a < 3; ++a) {
      if (!g.axis_moved[static_cast<size_t>(a)]) continue;
      ImGui::Text("%c travel/mm %.5f +- %.5f -> steps/mm x %.5f", axes[a], g.axis_scale(a), g.axis_scale_std(a),
                  g.steps_per_mm_factor(a));
    }
    if (std::isfinite(g.axis_angles_deg(0))) ImGui::Text("X-Y angle %.3f deg", g.axis_angles_deg(0));
    if (rig.mount_from_camera && rig.placement) {
      // The camera's full mounting, as the rig profile writes it.
      const Eigen::Vector3d& t = rig.mount_from_camera->translation;
      const Eigen::Vector3d& sd = rig.placement->std_mm;
      const Eigen::Vector3d m = RotationVectorDeg(rig.mount_from_camera->rotation);
      ImGui::TextColored(ImVec4(0.5f, 0.9f, 0.6f, 1.0f), "%s:", rig.mount_key.c_str());
      ImGui::Text("  position %.2f %.2f %.2f mm  +- %.2f %.2f %.2f", t.x(), t.y(), t.z(), sd.x(), sd.y(), sd.z());
      ImGui::Text("  rotation vector %.3f %.3f %.3f deg", m.x(), m.y(), m.z());
      if (rig.sim_mount_from_camera) {
        const Eigen::Vector3d truth = rig.sim_mount_from_camera->translation;
        ImGui::TextDisabled("  simulated rig's true position %.2f %.2f %.2f (error %.2f mm)", truth.x(), truth.y(), truth.z(),
                            (truth - t).norm());
      }
    } else {
      ImGui::TextWrapped("%s", g.observability.c_str());
    }
  }
  // Per-view errors.
  if (!rig.views.empty() && ImGui::BeginTable("##rig_views", 3, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV)) {
    ImGui::TableSetupColumn("pose X Y Z");
    ImGui::TableSetupColumn("board");
    ImGui::TableSetupColumn("RMS px");
    ImGui::TableHeadersRow();
    for (const auto& v : rig.views) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::Text("%.1f %.1f %.1f", v.position_mm.x(), v.position_mm.y(), v.position_mm.z());
      BoardCells(v.board_found, v.note, v.rms_px);
    }
    ImGui::EndTable();
  }
  if (rig.result) {
    ImGui::SetNextItemWidth(220.0f * scale);
    ImGui::InputText("##rig_save_path", rig_save_path_, sizeof(rig_save_path_));
    ImGui::SameLine();
    if (ImGui::Button("Save JSON")) context.actions.Post(actions::CalibRigSave{rig_save_path_});
    if (rig.mount_from_camera) {
      ImGui::SetNextItemWidth(220.0f * scale);
      ImGui::InputText("##rig_profile_path", rig_profile_path_, sizeof(rig_profile_path_));
      ImGui::SameLine();
      if (ImGui::Button("Save profile entry")) context.actions.Post(actions::CalibRigSave{rig_profile_path_});
    }
    for (const auto& f : rig.saved) ImGui::TextDisabled("saved %s", f.c_str());
  }
  ImGui::EndGroup();
  const ImVec2 bottom = ImGui::GetCursorScreenPos();
  ui["rig_rect"] = {top.x, top.y, ImGui::GetContentRegionAvail().x, bottom.y - top.y};
}

void CalibrationPanel::DrawBoardOrigin(PanelContext& context) {
  const RigCalibrationView& rig = context.state.calibration_rig;
  const float scale = context.fonts.scale;
  // The camera's position needs where the board is: touched off with the tool tip on the
  // board's first inner corner (a camera on the carriage), or typed (a board on the carriage).
  ImGui::TextDisabled("Board origin (first inner corner) for the camera's position:");
  ImGui::BeginDisabled(rig.phase == "moving" || rig.phase == "settling");
  if (ImGui::Button("Record board origin")) context.actions.Post(actions::CalibRigTouchOff{static_cast<double>(rig_origin_std_mm_)});
  if (ImGui::IsItemHovered()) {
    ImGui::SetTooltip("Jog the tool tip onto the board's first inner corner, then press: the machine position plus the "
                      "profile's tool offset gives the origin.");
  }
  ImGui::SameLine();
  ImGui::SetNextItemWidth(170.0f * scale);
  ImGui::InputFloat3("##origin", rig_origin_, "%.2f");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(50.0f * scale);
  ImGui::InputFloat("+-##origin_std", &rig_origin_std_mm_, 0.0f, 0.0f, "%.2f");
  ImGui::SameLine();
  if (ImGui::Button("Set typed origin")) {
    context.actions.Post(actions::CalibRigOrigin{rig_origin_[0], rig_origin_[1], rig_origin_[2], static_cast<double>(rig_origin_std_mm_)});
  }
  ImGui::EndDisabled();
  if (rig.board_origin_mm) {
    const Eigen::Vector3d& o = *rig.board_origin_mm;
    ImGui::Text("origin %.2f %.2f %.2f mm +- %.2f (%s)", o.x(), o.y(), o.z(), rig.board_origin_std_mm, rig.board_origin_from.c_str());
  }
}

void CalibrationPanel::DrawSetup(PanelContext& context) {
  const AppState& state = context.state;
  const Settings& s = state.settings;
  const CalibrationView& view = state.calibration;
  if (board_text_[0] == '\0') std::snprintf(board_text_, sizeof(board_text_), "%s", s.calib_board.c_str());
  if (square_mm_ <= 0.0f) square_mm_ = static_cast<float>(s.calib_square_mm);
  if (model_index_ < 0) {
    model_index_ = 0;
    for (int i = 0; i < 3; ++i) {
      if (s.calib_model == kModels[i]) model_index_ = i;
    }
  }
  const float scale = context.fonts.scale;
  ImGui::BeginDisabled(view.active);
  ImGui::SetNextItemWidth(70.0f * scale);
  ImGui::InputText("board", board_text_, sizeof(board_text_));
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled)) ImGui::SetTooltip("inner corners, columns x rows");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(80.0f * scale);
  ImGui::InputFloat("square mm", &square_mm_, 0.0f, 0.0f, "%.1f");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(100.0f * scale);
  ImGui::Combo("model", &model_index_, kModels, 3);
  ImGui::SameLine();
  if (view.active) stereo_ = view.stereo;
  ImGui::Checkbox("stereo", &stereo_);
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled)) {
    ImGui::SetTooltip("calibrate a stereo pair from side-by-side frames (left | right)");
  }
  ImGui::EndDisabled();
  ImGui::SameLine();
  if (!view.active) {
    if (ImGui::Button("Start")) {
      context.actions.Post(
          actions::CalibStart{board_text_, static_cast<double>(square_mm_), kModels[model_index_], stereo_});
    }
    return;
  }
  if (ImGui::Button("Stop")) context.actions.Post(actions::CalibStop{});
  ImGui::SameLine();
  bool auto_capture = view.auto_capture;
  if (ImGui::Checkbox("Auto-capture", &auto_capture)) context.actions.Post(actions::CalibAutoCapture{auto_capture});
  ImGui::SameLine();
  if (ImGui::Button("Capture")) context.actions.Post(actions::CalibCapture{});
  ImGui::SameLine();
  const bool running = view.solve_state == "running";
  const int views = view.snapshot ? static_cast<int>(view.snapshot->views.size()) : 0;
  ImGui::BeginDisabled(running || views < 3);
  if (ImGui::Button("Solve")) context.actions.Post(actions::CalibSolve{});
  ImGui::EndDisabled();
  if (running) {
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) context.actions.Post(actions::CalibCancel{});
    ImGui::SameLine();
    ImGui::ProgressBar(static_cast<float>(view.solve_fraction), ImVec2(160.0f * scale, 0), view.solve_stage.c_str());
  }
}

void CalibrationPanel::DrawLive(PanelContext& context) {
  const CalibrationView& view = context.state.calibration;
  nlohmann::json& ui = context.ui["calibration"];
  const CalibrationSnapshot* snap = view.snapshot.get();
  if (snap == nullptr || snap->preview_bgr.empty()) {
    ImGui::TextDisabled(context.state.camera.stats.open ? "waiting for the first frame..." : "no camera open");
    return;
  }
  const auto& fb = snap->feedback;
  const ImVec4 colour = fb.decision == calibration::CaptureDecision::kCaptured ? ImVec4(0.4f, 1.0f, 0.4f, 1.0f)
                        : fb.board_found                                      ? ImVec4(0.9f, 0.9f, 0.5f, 1.0f)
                                                                              : ImVec4(1.0f, 0.6f, 0.4f, 1.0f);
  ImGui::TextColored(colour, "%s", fb.message.empty() ? calibration::CaptureDecisionName(fb.decision) : fb.message.c_str());
  if (view.stereo) {
    ImGui::Text("left | right:  board %s in the left, %s in the right", fb.left_found ? "found" : "not found",
                fb.right_found ? "found" : "not found");
  }
  if (!snap->coverage.hint.text.empty()) ImGui::Text("Next: %s", snap->coverage.hint.text.c_str());

  if (snap->frame_sequence != preview_sequence_) {
    preview_texture_.Upload(snap->preview_bgr);
    if (!snap->heat_bgr.empty()) heat_texture_.Upload(snap->heat_bgr);
    preview_sequence_ = snap->frame_sequence;
  }
  const float avail_w = ImGui::GetContentRegionAvail().x;
  const float side_w = std::min(260.0f * context.fonts.scale, 0.4f * avail_w);
  const float preview_h = std::max(80.0f, std::min(0.34f * ImGui::GetContentRegionAvail().y, 300.0f * context.fonts.scale));
  ImGui::BeginGroup();
  ui["preview_rect"] = FittedImage(preview_texture_, avail_w - side_w - 8.0f, preview_h);
  ImGui::EndGroup();
  ImGui::SameLine();
  ImGui::BeginGroup();
  // ROS camera_calibration's bars: how much of each range the held views span.
  nlohmann::json bars = nlohmann::json::array();
  for (const auto& bar : snap->coverage.bars) {
    char label[64];
    std::snprintf(label, sizeof(label), "%s %.0f%%", bar.name.c_str(), 100.0 * bar.progress);
    const ImVec2 at = ImGui::GetCursorScreenPos();
    ImGui::PushStyleColor(ImGuiCol_PlotHistogram, bar.progress >= 1.0 ? ImVec4(0.3f, 0.8f, 0.3f, 1.0f)
                                                                      : ImVec4(0.85f, 0.6f, 0.2f, 1.0f));
    ImGui::ProgressBar(static_cast<float>(std::clamp(bar.progress, 0.0, 1.0)), ImVec2(side_w, 0), label);
    ImGui::PopStyleColor();
    bars.push_back({{"name", bar.name}, {"rect", {at.x, at.y, side_w, ImGui::GetFrameHeight()}}});
  }
  ui["bars"] = bars;
  ImGui::Text("coverage %.0f%% of the image", 100.0 * snap->coverage.covered_fraction);
  if (heat_texture_.valid() && !snap->heat_bgr.empty()) {
    ui["heat_rect"] = FittedImage(heat_texture_, side_w, preview_h * 0.6f);
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("where corners have been seen (more = warmer)");
  }
  ImGui::EndGroup();
}

void CalibrationPanel::DrawViews(PanelContext& context) {
  const CalibrationView& view = context.state.calibration;
  const CalibrationSnapshot* snap = view.snapshot.get();
  const size_t count = snap ? snap->views.size() : 0;
  ImGui::Text("%zu %s%s", count, view.stereo ? "pair" : "view", count == 1 ? "" : "s");
  if (count == 0) return;
  ImGui::SameLine();
  if (ImGui::SmallButton("Clear all")) context.actions.Post(actions::CalibClearViews{});
  const float rows = std::min<float>(7.5f, count + 1.5f);
  const ImGuiTableFlags flags = ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_BordersInnerV;
  if (!ImGui::BeginTable("##calib_views", 6, flags, ImVec2(0, ImGui::GetTextLineHeightWithSpacing() * rows))) return;
  ImGui::TableSetupScrollFreeze(0, 1);
  ImGui::TableSetupColumn("id");
  ImGui::TableSetupColumn("tilt");
  ImGui::TableSetupColumn("quality");
  ImGui::TableSetupColumn(view.stereo ? "RMS px L / R" : "RMS px");
  ImGui::TableSetupColumn("effect");
  ImGui::TableSetupColumn("");
  ImGui::TableHeadersRow();
  // The worst view (largest RMS) stands out, so the operator knows which one to drop.
  double worst = 0.0;
  for (const auto& [id, rms] : view.view_rms_px) worst = std::max(worst, rms);
  for (const auto& v : snap->views) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::Text("%d", v.id);
    ImGui::TableNextColumn();
    ImGui::Text("%.0f deg", v.quality.tilt_deg);
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(v.quality.usable() ? "usable" : v.quality.Summary().c_str());
    ImGui::TableNextColumn();
    if (auto pair = view.pair_rms_px.find(v.id); view.stereo && pair != view.pair_rms_px.end()) {
      const bool is_worst = view.view_rms_px.count(v.id) && view.view_rms_px.at(v.id) >= worst && view.view_rms_px.size() > 1;
      const ImVec4 colour = is_worst ? ImVec4(1.0f, 0.6f, 0.3f, 1.0f) : ImGui::GetStyleColorVec4(ImGuiCol_Text);
      ImGui::TextColored(colour, "%.3f/%.3f", pair->second.first, pair->second.second);
    } else if (auto it = view.view_rms_px.find(v.id); it != view.view_rms_px.end()) {
      if (it->second >= worst && view.view_rms_px.size() > 1) {
        ImGui::TextColored(ImVec4(1.0f, 0.6f, 0.3f, 1.0f), "%.3f", it->second);
      } else {
        ImGui::Text("%.3f", it->second);
      }
    } else if (auto r = view.view_rejected.find(v.id); r != view.view_rejected.end()) {
      ImGui::TextDisabled("left out");
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", r->second.c_str());
    } else {
      ImGui::TextDisabled("-");
    }
    ImGui::TableNextColumn();
    if (auto it = view.view_effect_sigmas.find(v.id); it != view.view_effect_sigmas.end() && std::isfinite(it->second)) {
      ImGui::Text("%.2f sigma", it->second);
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("how far the intrinsics move without this view");
    } else {
      ImGui::TextDisabled("-");
    }
    ImGui::TableNextColumn();
    ImGui::PushID(v.id);
    if (ImGui::SmallButton("remove")) context.actions.Post(actions::CalibRemoveView{v.id});
    ImGui::PopID();
  }
  ImGui::EndTable();
}

void CalibrationPanel::DrawReport(PanelContext& context) {
  const CalibrationView& view = context.state.calibration;
  if (view.solve_state == "failed" || view.solve_state == "cancelled") {
    ImGui::TextColored(ImVec4(1.0f, 0.5f, 0.4f, 1.0f), "solve %s: %s", view.solve_state.c_str(), view.solve_error.c_str());
  }
  if (!view.report) return;
  if (view.report->stereo) {
    DrawStereoReport(context);
    return;
  }
  const calibration::CameraReport& left = view.report->left;
  const calibration::MonoCalibration& c = left.calibration;
  ImGui::Text("RMS %.3f px over %zu views (%d corners rejected)", c.rms_px, c.views.size(), c.corners_rejected);
  if (left.cross_validation) ImGui::Text("held-out error %.3f px (%d folds)", left.cross_validation->heldout_rms_px, left.cross_validation->folds);
  if (left.opencv) ImGui::Text("plain OpenCV on the same corners: RMS %.3f px", left.opencv->rms_px);
  // fx fy cx cy on the left, the lens coefficients on the right.
  if (ImGui::BeginTable("##intrinsics", 2, ImGuiTableFlags_SizingStretchSame)) {
    const size_t rows = std::max<size_t>(4, c.intrinsics.size() > 4 ? c.intrinsics.size() - 4 : 0);
    for (size_t r = 0; r < rows; ++r) {
      ImGui::TableNextRow();
      for (size_t i : {r, r + 4}) {
        ImGui::TableNextColumn();
        if ((i == r && r >= 4) || i >= c.intrinsics.size()) continue;
        const auto& p = c.intrinsics[i];
        if (std::isfinite(p.std_dev)) {
          ImGui::Text("%-3s %.4f +- %.4f", p.name.c_str(), p.value, p.std_dev);
        } else {
          ImGui::Text("%-3s %.4f", p.name.c_str(), p.value);
        }
      }
    }
    ImGui::EndTable();
  }
  if (left.uncertainty && !view.uncertainty_bgr.empty()) {
    ImGui::BeginGroup();
    ImGui::TextWrapped("projection uncertainty at %.0f mm: centre %.2f, mean %.2f, max %.2f px", left.uncertainty->working_distance,
                left.uncertainty->centre_px, left.uncertainty->mean_px, left.uncertainty->max_px);
    if (uncertainty_revision_ != view.report_revision) {
      uncertainty_texture_.Upload(view.uncertainty_bgr);
      uncertainty_revision_ = view.report_revision;
    }
    const float width = std::min(260.0f * context.fonts.scale, ImGui::GetContentRegionAvail().x);
    const float room = ImGui::GetContentRegionAvail().y - ImGui::GetFrameHeightWithSpacing() - 4.0f;
    context.ui["calibration"]["uncertainty_rect"] =
        FittedImage(uncertainty_texture_, width, std::max(40.0f, std::min(0.75f * width, room)));
    ImGui::EndGroup();
  }
  for (const auto& note : left.notes) ImGui::TextDisabled("%s", note.c_str());
  DrawSave(context);
}

void CalibrationPanel::DrawSave(PanelContext& context) {
  ImGui::SetNextItemWidth(240.0f * context.fonts.scale);
  ImGui::InputText("##save_path", save_path_, sizeof(save_path_));
  ImGui::SameLine();
  if (ImGui::Button("Save OpenCV")) context.actions.Post(actions::CalibSave{save_path_, "opencv"});
  ImGui::SameLine();
  if (ImGui::Button("Save ROS")) context.actions.Post(actions::CalibSave{save_path_, "ros"});
  for (const auto& f : context.state.calibration.saved) ImGui::TextDisabled("saved %s", f.c_str());
}

void CalibrationPanel::DrawStereoReport(PanelContext& context) {
  const CalibrationView& view = context.state.calibration;
  const calibration::StereoCalibration& st = *view.report->stereo;
  auto estimate = [&st](const char* name) -> const calibration::ParameterEstimate* {
    for (const auto& p : st.pose) {
      if (p.name == name) return &p;
    }
    return nullptr;
  };
  if (const auto* b = estimate("baseline")) {
    ImGui::Text("baseline %.3f +- %.3f mm", b->value, b->std_dev);
  }
  const Eigen::Vector3d t = st.right_from_left.translation;
  ImGui::Text("T (right from left) %.3f %.3f %.3f mm", t.x(), t.y(), t.z());
  const auto* rx = estimate("rx_deg");
  const auto* ry = estimate("ry_deg");
  const auto* rz = estimate("rz_deg");
  if (rx && ry && rz) {
    ImGui::TextWrapped("R (deg) %.3f %.3f %.3f  +- %.3f %.3f %.3f", rx->value, ry->value, rz->value, rx->std_dev, ry->std_dev,
                rz->std_dev);
  }
  ImGui::Text("RMS %.3f px over %d pairs (plain OpenCV %.3f px)", st.rms_px, st.pairs_used, st.opencv_rms_px);
  if (!st.rejected_pairs.empty()) ImGui::TextDisabled("%zu pairs left out", st.rejected_pairs.size());
  ImGui::TextWrapped("epipolar error after rectification: median %.3f, RMS %.3f, p95 %.3f, max %.3f px",
              st.epipolar.median_px, st.epipolar.rms_px, st.epipolar.p95_px, st.epipolar.max_px);
  auto intrinsics = [](const char* side, const std::vector<calibration::ParameterEstimate>& p) {
    if (p.size() < 4) return;
    ImGui::TextWrapped("%s fx %.2f fy %.2f cx %.2f cy %.2f (+- %.2f %.2f %.2f %.2f)", side, p[0].value, p[1].value, p[2].value,
                p[3].value, p[0].std_dev, p[1].std_dev, p[2].std_dev, p[3].std_dev);
  };
  intrinsics("left ", st.left_intrinsics);
  intrinsics("right", st.right_intrinsics);
  if (!st.covariance_note.empty()) ImGui::TextDisabled("%s", st.covariance_note.c_str());

  // The rectified live view: corresponding points on the same row in both halves.
  const CalibrationSnapshot* snap = view.snapshot.get();
  if (snap != nullptr && !snap->rectified_bgr.empty()) {
    if (snap->rectified_sequence != rectified_sequence_) {
      rectified_texture_.Upload(snap->rectified_bgr);
      rectified_sequence_ = snap->rectified_sequence;
    }
    if (std::isfinite(snap->live_epipolar_rms_px)) {
      ImGui::Text("rectified (live): corners' row difference RMS %.2f, max %.2f px", snap->live_epipolar_rms_px,
                  snap->live_epipolar_max_px);
    } else {
      ImGui::TextUnformatted("rectified (live)");
    }
    const float width = ImGui::GetContentRegionAvail().x;
    const float room = ImGui::GetContentRegionAvail().y - ImGui::GetFrameHeightWithSpacing() - 4.0f;
    context.ui["calibration"]["rectified_rect"] =
        FittedImage(rectified_texture_, width, std::max(40.0f, std::min(0.4f * width, room)));
  }
  DrawSave(context);
}

}  // namespace anthesis::gui
