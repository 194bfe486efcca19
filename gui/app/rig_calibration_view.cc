#include "gui/app/rig_calibration_view.h"

#include <cmath>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "gui/app/view_json.h"

namespace anthesis::gui {

Eigen::Vector3d RotationVectorDeg(const Eigen::Quaterniond& rotation) {
  const Eigen::AngleAxisd aa(rotation.normalized());
  return aa.axis() * aa.angle() * 180.0 / M_PI;
}

void RigCalibrationView::UpdatePlacement() {
  placement.reset();
  mount_from_camera.reset();
  if (!result || !board_origin_mm) return;
  placement = calibration::PlaceCamera(*result, *board_origin_mm, board_origin_std_mm);
  // The carriage's axes are the gantry's (gantry_from_carriage is a translation by the machine
  // position), so the camera's rotation on the carriage is R^T, and its centre at machine zero
  // is its position on the carriage; a fixed camera's is its place on the frame.
  mount_from_camera = Rigid3(result->camera_from_gantry.conjugate(), placement->camera_in_gantry_at_zero_mm);
}

Expected<std::string> RigCalibrationView::ProfileCameraYaml(const robot::CameraProfile& profile_camera) const {
  if (!mount_from_camera) {
    return MakeError(ErrorCode::kFailedPrecondition, "the camera's position needs the board origin: touch it off or type it, after the solve");
  }
  const Eigen::Matrix3d r = mount_from_camera->RotationMatrix();
  const Eigen::Vector3d& t = mount_from_camera->translation;
  YAML::Emitter out;
  out << YAML::Comment("camera '" + profile_camera.name + "' as solved by the calibration wizard's camera-to-rig step");
  out << YAML::BeginSeq << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << profile_camera.name;
  out << YAML::Key << "source" << YAML::Value << profile_camera.source;
  out << YAML::Key << "width" << YAML::Value << profile_camera.width;
  out << YAML::Key << "height" << YAML::Value << profile_camera.height;
  // The intrinsics as the profile gives them (the step does not change them).
  if (profile_camera.intrinsics) {
    const calibration::CameraModel& m = *profile_camera.intrinsics;
    out << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "fx" << YAML::Value << m.fx << YAML::Key << "fy" << YAML::Value << m.fy;
    out << YAML::Key << "cx" << YAML::Value << m.cx << YAML::Key << "cy" << YAML::Value << m.cy;
    out << YAML::Key << "lens" << YAML::Value << calibration::LensModelName(m.lens);
    out << YAML::Key << "distortion" << YAML::Value << YAML::Flow << m.distortion << YAML::EndMap;
  } else if (!profile_camera.calibration_file.empty()) {
    out << YAML::Key << "calibration_file" << YAML::Value << profile_camera.calibration_file.string();
  }
  out << YAML::Key << mount_key << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "translation_mm" << YAML::Value << YAML::Flow << std::vector<double>{t.x(), t.y(), t.z()};
  out << YAML::Key << "rotation_matrix" << YAML::Value << YAML::BeginSeq;
  for (int row = 0; row < 3; ++row) out << YAML::Flow << std::vector<double>{r(row, 0), r(row, 1), r(row, 2)};
  out << YAML::EndSeq << YAML::EndMap << YAML::EndMap << YAML::EndSeq;
  if (!out.good()) return MakeError(ErrorCode::kInternal, "the camera entry could not be written: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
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
  if (board_origin_mm) {
    j["board_origin_in_gantry_mm"] = Vector(*board_origin_mm);
    j["board_origin_std_mm"] = board_origin_std_mm;
    j["board_origin_from"] = board_origin_from;
  }
  if (placement && mount_from_camera) {
    j["camera_in_gantry_at_zero_mm"] = Vector(placement->camera_in_gantry_at_zero_mm);
    j["camera_in_gantry_std_mm"] = Vector(placement->std_mm);
    const Eigen::Matrix3d r = mount_from_camera->RotationMatrix();
    j[mount_key] = {{"translation_mm", Vector(mount_from_camera->translation)},
                    {"translation_std_mm", Vector(placement->std_mm)},
                    {"rotation_matrix", {{r(0, 0), r(0, 1), r(0, 2)}, {r(1, 0), r(1, 1), r(1, 2)}, {r(2, 0), r(2, 1), r(2, 2)}}},
                    {"rotation_vector_deg", Vector(RotationVectorDeg(mount_from_camera->rotation))},
                    {"rotation_std_deg", Vector(g.rotation_std_deg)}};
  }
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
  j["has_board_origin"] = board_origin_mm.has_value();
  j["placed"] = mount_from_camera.has_value();
  j["mount_key"] = mount_key;
  if (sim_board_origin_mm || sim_mount_from_camera) {
    nlohmann::json truth;
    if (sim_board_origin_mm) truth["board_origin_mm"] = Vector(*sim_board_origin_mm);
    if (sim_mount_from_camera) {
      truth["mount_translation_mm"] = Vector(sim_mount_from_camera->translation);
      truth["mount_rotation_vector_deg"] = Vector(RotationVectorDeg(sim_mount_from_camera->rotation));
    }
    j["sim_truth"] = truth;
  }
  return j;
}

}  // namespace anthesis::gui
