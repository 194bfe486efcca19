#include "gui/app/arm_board.h"

#include <Eigen/Geometry>

namespace anthesis::gui {

namespace {
constexpr double kClampStandoffMm = 60.0;  // flange face to the board's centre
}  // namespace

Rigid3 ArmBoardTarget::BaseFromCamera(const AxisPositions& gantry) const {
  // The camera in the gantry frame, the arm's base on the carriage.
  return (GantryFromCarriage(gantry) * carriage_from_base).Inverse() * GantryFromCamera(camera, gantry);
}

Rigid3 ArmBoardTarget::CameraFromWorld(const AxisPositions& gantry, const robot::JointAngles& q) const {
  return BaseFromCamera(gantry).Inverse() * arm->FlangePose(q) * flange_from_world;
}

Expected<ArmBoardTarget> ClampArmBoard(const robot::RigProfile& profile, const robot::CameraProfile& camera,
                                       const robot::sim::ChessboardTarget& board_world) {
  if (!profile.arm) return MakeError(ErrorCode::kUnsupported, "this rig has no arm to clamp the board on");
  auto arm = robot::ArmKinematics::Create(profile.arm->arm);
  if (!arm.ok()) return arm.error();
  ArmBoardTarget target;
  target.camera = camera;
  target.carriage_from_base = profile.arm->carriage_from_base;
  target.arm = std::make_shared<const robot::ArmKinematics>(std::move(arm).value());
  // The printed face looks along the flange's +z: board z (into the board) = -flange z.
  const Eigen::Matrix3d flip = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d centre_in_flange(0.0, 0.0, kClampStandoffMm);
  const Rigid3 flange_from_sim_board(flip, centre_in_flange - flip * board_world.CentreInBoard());
  target.flange_from_world = flange_from_sim_board * board_world.world_from_board.Inverse();
  const Eigen::Vector3d first_corner = board_world.CornersInBoard().front();
  target.flange_from_board = flange_from_sim_board * Rigid3(Eigen::Matrix3d::Identity(), first_corner);
  return target;
}

robot::JointAngles JointsFromBoard(const AxisPositions& board) {
  robot::JointAngles q{};
  for (size_t i = 0; i < 6; ++i) {
    auto it = board.find(static_cast<char>('1' + i));
    q[i] = it == board.end() ? 0.0 : it->second * M_PI / 180.0;
  }
  return q;
}

AxisPositions JointsToBoard(const std::array<double, 6>& joints_deg) {
  AxisPositions out;
  for (size_t i = 0; i < 6; ++i) out[static_cast<char>('1' + i)] = joints_deg[i];
  return out;
}

}  // namespace anthesis::gui
