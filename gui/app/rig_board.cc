#include "gui/app/rig_board.h"

#include <Eigen/Geometry>

namespace anthesis::gui {

namespace {

constexpr double kFill = 0.45;         // board width / image width at the opening position
constexpr double kTiltXDeg = 12.0;     // a slight view angle: better conditioned than face-on
constexpr double kTiltYDeg = -8.0;

}  // namespace

Rigid3 RigBoardTarget::CameraFromWorld(const AxisPositions& position) const {
  const Rigid3 gantry_from_world = board_on_carriage ? GantryFromCarriage(position) * mount_from_world : mount_from_world;
  return GantryFromCamera(camera, position).Inverse() * gantry_from_world;
}

Expected<RigBoardTarget> PlaceRigBoard(const robot::CameraProfile& camera, const AxisPositions& at,
                                       const calibration::ChessboardSpec& board, double margin_mm) {
  const calibration::CameraModel model = ProfileCameraModel(camera);
  if (model.width <= 0 || model.fx <= 0.0) return MakeError(ErrorCode::kInvalidArgument, "camera '" + camera.name + "' has no usable intrinsics");
  const double board_width_mm = (board.cols + 1) * board.square_mm + 2.0 * margin_mm;
  const double distance = model.fx * board_width_mm / (kFill * model.width);
  // Face-on: camera x = world X, camera y = world -Z, camera z (forward) = world +Y; then tilted.
  Eigen::Matrix3d face_on;
  face_on << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(kTiltXDeg * M_PI / 180.0, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd(kTiltYDeg * M_PI / 180.0, Eigen::Vector3d::UnitY()))
                                   .toRotationMatrix();
  const Eigen::Matrix3d camera_from_world_rotation = tilt * face_on;
  const Eigen::Vector3d board_centre(0.0, 0.0, 400.0);
  const Eigen::Vector3d optical_axis_in_world = camera_from_world_rotation.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d camera_centre = board_centre - distance * optical_axis_in_world;
  const Rigid3 camera_from_world(Eigen::Quaterniond(camera_from_world_rotation),
                                 -(camera_from_world_rotation * camera_centre));
  RigBoardTarget target;
  target.camera = camera;
  target.board_on_carriage = camera.mount == robot::CameraMount::kGantry;
  const Rigid3 gantry_from_world = GantryFromCamera(camera, at) * camera_from_world;
  target.mount_from_world = target.board_on_carriage ? GantryFromCarriage(at).Inverse() * gantry_from_world : gantry_from_world;
  return target;
}

}  // namespace anthesis::gui
