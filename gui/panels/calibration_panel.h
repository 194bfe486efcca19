// The Calibration wizard: board and lens model, the live corners on the camera's frame, the
// X / Y / Size / Skew bars and the coverage heat map, the next-pose hint, auto-capture, the
// views with their per-view error and removal effect, the solve with progress, the report
// (std devs, held-out error, OpenCV on the same corners, the uncertainty map) and saving as
// OpenCV or ROS YAML; the camera-to-rig step, which drives the gantry through capture poses
// and solves the camera's rotation to the gantry axes and the travel per commanded mm.
#pragma once

#include <string>

#include "gui/panels/panel.h"
#include "gui/shell/texture.h"

namespace anthesis::gui {

class CalibrationPanel : public Panel {
 public:
  PanelInfo info() const override;
  void Draw(PanelContext& context) override;

 private:
  void DrawSetup(PanelContext& context);
  void DrawLive(PanelContext& context);
  void DrawViews(PanelContext& context);
  void DrawReport(PanelContext& context);
  void DrawStereoReport(PanelContext& context);
  void DrawSave(PanelContext& context);
  void DrawRigStep(PanelContext& context);

  Texture preview_texture_;
  int64_t preview_sequence_ = -1;
  Texture heat_texture_;
  Texture uncertainty_texture_;
  uint64_t uncertainty_revision_ = 0;
  char board_text_[32] = "";
  float square_mm_ = 0.0f;
  int model_index_ = -1;
  bool stereo_ = false;
  Texture rectified_texture_;
  int64_t rectified_sequence_ = -1;
  char save_path_[512] = "camera.yaml";
  Texture rig_view_texture_;
  uint64_t rig_view_revision_ = 0;
  float rig_step_mm_ = 40.0f;
  char rig_save_path_[512] = "camera_to_gantry.json";
  char rig_profile_path_[512] = "camera_mounting.yaml";
  float rig_origin_[3] = {0.0f, 0.0f, 0.0f};
  float rig_origin_std_mm_ = 0.5f;
  void DrawBoardOrigin(PanelContext& context);
  void DrawHandEyeStep(PanelContext& context);
  Texture hand_eye_texture_;
  uint64_t hand_eye_revision_ = 0;
  int hand_eye_views_ = 8;
  float hand_eye_angle_deg_ = 15.0f;
  char hand_eye_save_path_[512] = "hand_eye.json";
};

}  // namespace anthesis::gui
