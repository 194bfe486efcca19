// What the 3D view shows, in the gantry (world) frame, millimetres: built by the app layer from
// the rig profile, the machine's positions, the kinematics and the located flowers; the scene
// panel only turns it into VTK actors. Each part carries a revision so the view rebuilds only
// what changed.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace anthesis::gui {

struct SceneBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  std::string role;  // "frame", "carriage", "slide", "tool", "mount"
};

struct SceneFrustum {
  std::string name;  // camera name
  Eigen::Vector3d apex = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 4> corner_rays;  // world directions of the image corners
  Eigen::Vector3d optical_axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d image_up = -Eigen::Vector3d::UnitY();  // world direction of the image's up
  double horizontal_fov_deg = 40.0;
  double vertical_fov_deg = 30.0;
  double depth_mm = 400.0;
};

struct SceneFlower {
  int id = -1;
  Eigen::Vector3d pistil = Eigen::Vector3d::Zero();       // world, mm
  Eigen::Vector3d growth_axis = Eigen::Vector3d::UnitZ();  // unit, world
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // position uncertainty, mm^2
  double radius_mm = 25.0;
  bool reachable = true;
  bool checking = false;   // the approach planner has not answered for this pose yet
  std::string reach_note;  // "reachable", "checking", or why not (the approach planner's reason)
  bool selected = false;
};

// The markers' reachability checks (gui/app/reach_checker.h): planned on a worker.
struct ReachStatus {
  uint64_t requests = 0;       // checks submitted
  uint64_t applied = 0;        // results shown on the markers
  uint64_t stale_dropped = 0;  // results made from a pose or flowers that had changed
  int checking = 0;            // markers waiting for their verdict
  double last_check_ms = 0.0;  // worker time of the last applied check
  uint64_t submitted_frame = 0;  // UI frame of the last submit, and of the last applied result
  uint64_t applied_frame = 0;
};

struct ScenePointCloud {
  std::vector<Eigen::Vector3f> points;  // world, mm
  std::vector<std::array<unsigned char, 3>> colours;  // RGB
};

struct SceneContent {
  // The machine itself: changes when the profile does.
  uint64_t structure_revision = 0;
  std::string rig_name;
  std::vector<SceneBox> frame;          // fixed beams and rails
  SceneBox soft_limits;                 // where the carriage may go (machine coordinates)
  SceneBox workspace;                   // where the tool can reach
  bool has_workspace = false;
  Eigen::Vector3d floor_centre = Eigen::Vector3d::Zero();
  double floor_half_extent_mm = 1000.0;

  // The moving parts: change with every status report.
  uint64_t pose_revision = 0;
  std::vector<SceneBox> moving;                 // carriage, slides
  std::vector<Eigen::Vector3d> arm_joints;      // joint origins base -> flange, world
  bool has_arm = false;
  Eigen::Vector3d tool_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d tool_axis = -Eigen::Vector3d::UnitZ();  // spray or approach direction
  std::vector<SceneFrustum> frustums;

  // What the vision found.
  uint64_t flowers_revision = 0;
  std::vector<SceneFlower> flowers;
  std::vector<Eigen::Vector3d> approach_path;  // planned tool path to the selected flower
  ReachStatus reach;

  uint64_t cloud_revision = 0;
  std::shared_ptr<const ScenePointCloud> cloud;

  // The axis-aligned box around everything above (camera presets frame it).
  Eigen::Vector3d bounds_min = Eigen::Vector3d(-500, -500, 0);
  Eigen::Vector3d bounds_max = Eigen::Vector3d(500, 500, 500);

  nlohmann::json ToJson() const;  // counts and boxes for the state dump
};

}  // namespace anthesis::gui
