#include "gui/app/scene_content.h"

#include <algorithm>
#include <cmath>

namespace anthesis::gui {

namespace {
nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json BoxJson(const SceneBox& b) { return {{"min", Vec(b.min)}, {"max", Vec(b.max)}, {"role", b.role}}; }
}  // namespace

nlohmann::json SceneContent::ToJson() const {
  nlohmann::json j;
  j["rig"] = rig_name;
  j["structure_revision"] = structure_revision;
  j["pose_revision"] = pose_revision;
  j["frame_boxes"] = frame.size();
  j["soft_limits"] = BoxJson(soft_limits);
  if (has_workspace) j["workspace"] = BoxJson(workspace);
  nlohmann::json moving_json = nlohmann::json::array();
  for (const auto& b : moving) moving_json.push_back(BoxJson(b));
  j["moving"] = moving_json;
  j["has_arm"] = has_arm;
  nlohmann::json joints = nlohmann::json::array();
  for (const auto& p : arm_joints) joints.push_back(Vec(p));
  j["arm_joints"] = joints;
  j["tool_position"] = Vec(tool_position);
  j["tool_axis"] = Vec(tool_axis);
  nlohmann::json frustums_json = nlohmann::json::array();
  for (const auto& f : frustums) {
    frustums_json.push_back({{"name", f.name}, {"apex", Vec(f.apex)}, {"optical_axis", Vec(f.optical_axis)}});
  }
  j["frustums"] = frustums_json;
  nlohmann::json flowers_json = nlohmann::json::array();
  for (const auto& f : flowers) {
    flowers_json.push_back({{"id", f.id},
                            {"pistil", Vec(f.pistil)},
                            {"growth_axis", Vec(f.growth_axis)},
                            {"sigma_mm", std::sqrt(std::max(0.0, f.covariance.trace()))},
                            {"reachable", f.reachable},
                            {"checking", f.checking},
                            {"reach_note", f.reach_note},
                            {"selected", f.selected}});
  }
  j["flowers"] = flowers_json;
  j["reach"] = {{"requests", reach.requests},
                {"applied", reach.applied},
                {"stale_dropped", reach.stale_dropped},
                {"checking", reach.checking},
                {"last_check_ms", reach.last_check_ms},
                {"submitted_frame", reach.submitted_frame},
                {"applied_frame", reach.applied_frame}};
  j["approach_path_points"] = approach_path.size();
  j["cloud_points"] = cloud ? cloud->points.size() : 0;
  j["bounds"] = {{"min", Vec(bounds_min)}, {"max", Vec(bounds_max)}};
  return j;
}

}  // namespace anthesis::gui
