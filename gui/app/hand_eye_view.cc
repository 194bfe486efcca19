#include "gui/app/hand_eye_view.h"

#include <cmath>

#include <Eigen/Geometry>

#include "gui/app/rig_calibration_view.h"
#include "gui/app/view_json.h"

namespace anthesis::gui {

namespace {

nlohmann::json PoseJson(const Rigid3& pose) {
  const Eigen::Quaterniond& q = pose.rotation;
  return {{"translation_mm", Vector(pose.translation)},
          {"rotation_vector_deg", Vector(RotationVectorDeg(q))},
          {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}}};
}

}  // namespace

nlohmann::json HandEyeView::ResultJson() const {
  nlohmann::json j = {{"command", "calibration wizard: hand-eye"}, {"camera", camera}, {"setup", setup}};
  nlohmann::json per_view = nlohmann::json::array();
  for (const auto& v : views) {
    per_view.push_back({{"joints_deg", v.joints_deg}, {"board_found", v.board_found}, {"rms_px", Number(v.rms_px)}, {"note", v.note}});
  }
  j["per_view"] = per_view;
  if (!result) return j;
  const calibration::HandEyeCalibration& h = *result;
  const bool in_hand = h.setup == calibration::HandEyeSetup::kEyeInHand;
  j["views"] = h.view_rms_px.size();
  j[in_hand ? "gripper_from_camera" : "base_from_camera"] = PoseJson(h.camera_mount);
  nlohmann::json parameters = nlohmann::json::object();
  for (const calibration::ParameterEstimate& p : h.camera_mount_parameters) {
    parameters[p.name] = {{"value", p.value}, {"std_dev", Number(p.std_dev)}};
  }
  j["camera_mount_parameters"] = parameters;
  j[in_hand ? "base_from_board" : "gripper_from_board"] = PoseJson(h.board_mount);
  j["rms_px"] = h.rms_px;
  j["opencv_rms_px"] = h.opencv_rms_px;
  j["opencv_method"] = h.opencv_method;
  if (mount_from_camera) j[mount_key] = PoseJson(*mount_from_camera);
  return j;
}

nlohmann::json HandEyeView::ToJson() const {
  nlohmann::json j = ResultJson();
  j.erase("command");
  j["phase"] = phase;
  j["fraction"] = fraction;
  j["stage"] = stage;
  j["error"] = error;
  j["poses"] = poses_deg;
  j["rejected"] = rejected;
  j["visited"] = visited;
  j["solved"] = result.has_value();
  j["saved"] = saved;
  j["revision"] = revision;
  j["mount_key"] = mount_key;
  if (sim_base_from_camera && sim_flange_from_board) {
    j["sim_truth"] = {{"base_from_camera", PoseJson(*sim_base_from_camera)}, {"gripper_from_board", PoseJson(*sim_flange_from_board)}};
  }
  return j;
}

}  // namespace anthesis::gui
