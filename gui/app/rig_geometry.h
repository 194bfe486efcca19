// The rig as the 3D view draws it, from its profile: a Cartesian gantry (posts, rails, bridge,
// carriage, Z slide) or a carriage on floor rails, the soft-limit box of the carriage, the
// tool's workspace, the cameras' frustums, and where the moving parts are for a given machine
// position. World frame = the gantry frame of robot/rig_profile.h, millimetres.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "calibration/rigid3.h"
#include "gui/app/scene_content.h"
#include "robot/rig_profile.h"

namespace anthesis::gui {

// The gantry controller's machine position by axis letter ('X' -> mm); missing axes are 0.
using AxisPositions = std::map<char, double>;

// Where GRBL puts the gantry after homing (the home end minus the pull-off), per axis.
AxisPositions HomePositions(const robot::RigProfile& profile);

// gantry_from_carriage for a machine position (a pure translation by the declared axes).
Rigid3 GantryFromCarriage(const AxisPositions& position);

// The camera's pose in the gantry frame at a machine position.
Rigid3 GantryFromCamera(const robot::CameraProfile& camera, const AxisPositions& position);

// The camera model of a profile camera: its inline intrinsics, else an ideal pinhole with a
// 60 degree horizontal field of view at the profile's image size (a calibration file is read
// by the calibration module, not here).
calibration::CameraModel ProfileCameraModel(const robot::CameraProfile& camera);

// The fixed structure: frame, soft limits, workspace, floor; bumps structure_revision.
void BuildRigStructure(const robot::RigProfile& profile, SceneContent& scene);

// The moving parts at a machine position, and the arm's joint origins in the gantry frame when
// the kinematics gave them (base -> flange, then the tool point); bumps pose_revision.
void UpdateRigPose(const robot::RigProfile& profile,
                   const AxisPositions& position,
                   const std::optional<std::vector<Eigen::Vector3d>>& arm_points_in_carriage,
                   SceneContent& scene);

}  // namespace anthesis::gui
