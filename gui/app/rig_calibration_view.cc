#include "gui/app/rig_calibration_view.h"

#include <cmath>

#include <Eigen/Geometry>

namespace anthesis::gui {

namespace {

nlohmann::json Number(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr); }

nlohmann::json Vector(const Eigen::Vector3d& v) { return {Number(v.x()), Number(v.y()), Number(v.z())}; }

}  // namespace

Eigen::Vector3d RotationVectorDeg(const Eigen::Quaterniond& rotation) {
  const Eigen::AngleAxisd aa(rotation.normalized());
  return aa.axis() * aa.angle() * 180.0 / M_PI;
}

nlohmann::json RigCalibrationView::ResultJson() const {
  nlohmann::json j = {{"command", "calibration wizard: camera to gantry"},
                      {"camera", camera},
                      {"board_on_carriage", board_on_carriage},
                      {"intrinsics_from", intrinsics_from}};
  nlohmann::json per_view = nlohmann::json::array();
  for (const auto& v : views) {
    per_view.push_back({{"position_mm", Vector(v.position_mm)}, {"board_found", v.board_found},
                        {"rms_px", Number(v.rms_px)}, {"note", v.note}});
  }
  j["per_view"] = per_view;
  if (!result) return j;
  const calibration::GantryCalibration& g = *result;
  const Eigen::Quaterniond& q = g.camera_from_gantry;
  j["camera_from_gantry"] = {{"rotation_vector_deg", Vector(RotationVectorDeg(q))},
                             {"rotation_std_deg", Vector(g.rotation_std_deg)},
                             {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}}};
  j["axis_moved"] = g.axis_moved;
  j["axis_scale"] = Vector(g.axis_scale);
  j["axis_scale_std"] = Vector(g.axis_scale_std);
  j["steps_per_mm_factor"] = Vector(g.steps_per_mm_factor);
  j["axis_angles_deg"] = {{"xy", Number(g.axis_angles_deg(0))}, {"xz", Number(g.axis_angles_deg(1))}, {"yz", Number(g.axis_angles_deg(2))}};
  j["translation_observable"] = g.translation_observable;
  j["observability"] = g.observability;
  j["rms_px"] = g.rms_px;
  j["linear_fit_rms_mm"] = g.linear_fit_rms_mm;
  return j;
}

nlohmann::json RigCalibrationView::ToJson() const {
  nlohmann::json j = ResultJson();
  j.erase("command");
  j["phase"] = phase;
  j["fraction"] = fraction;
  j["stage"] = stage;
  j["error"] = error;
  nlohmann::json planned = nlohmann::json::array();
  for (const auto& p : poses) planned.push_back(Vector(p));
  j["poses"] = planned;
  j["visited"] = visited;
  j["solved"] = result.has_value();
  j["saved"] = saved;
  j["revision"] = revision;
  return j;
}

}  // namespace anthesis::gui
