#include "gui/app/hand_eye_poses.h"

#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include "calibration/board_observation.h"
#include "calibration/mono_calibration.h"
#include "robot/approach_planner.h"

namespace anthesis::gui {

namespace {

constexpr double kMaxJointChangeRad = M_PI / 2;  // a pose needing a wrist flip is left out
constexpr double kMaxTiltDeg = 60.0;             // board normal to the viewing ray

// Why the board would not be wholly seen from `camera_from_board`, or "" when it would.
std::string Unseen(const HandEyePlanInput& input, const Rigid3& camera_from_board) {
  for (const Eigen::Vector3d& corner : input.board.BoardPoints()) {
    const Eigen::Vector3d p = camera_from_board * corner;
    if (p.z() <= 1.0) return "the board would be behind the camera";
    const Eigen::Vector2d px = input.model.Project(p);
    if (!px.allFinite() || px.x() < input.margin_px || px.y() < input.margin_px || px.x() > input.model.width - input.margin_px ||
        px.y() > input.model.height - input.margin_px) {
      return "the board would leave the image";
    }
  }
  const Eigen::Vector3d normal = camera_from_board.RotationMatrix().col(2);
  const Eigen::Vector3d ray = camera_from_board.translation.normalized();
  const double tilt = std::acos(std::min(1.0, std::abs(normal.dot(ray)))) * 180.0 / M_PI;
  if (tilt > kMaxTiltDeg) return "the board would be seen too obliquely";
  return "";
}

// Why the arm controller would refuse joints `q` (an axis outside its soft limits), or "".
std::string OutsideSoftLimits(const robot::JointAngles& q, const robot::ArmMount& mount, const robot::ControllerProfile& controller) {
  const std::vector<double> axes = robot::AxesFromJoints(q, mount);
  for (size_t i = 0; i < axes.size() && i < controller.axes.size(); ++i) {
    const robot::AxisProfile& axis = controller.axes[i];
    if (axes[i] < axis.min || axes[i] > axis.max) {
      char text[160];
      std::snprintf(text, sizeof(text), "axis %c would be at %.1f deg, outside the soft limits %.1f..%.1f", axis.letter, axes[i], axis.min,
                    axis.max);
      return text;
    }
  }
  return "";
}

}  // namespace

Rigid3 NominalBaseFromCamera(const robot::RigProfile& profile, const robot::CameraProfile& camera, const AxisPositions& gantry) {
  return (GantryFromCarriage(gantry) * profile.arm->carriage_from_base).Inverse() * GantryFromCamera(camera, gantry);
}

Expected<HandEyePlan> PlanHandEyePoses(const HandEyePlanInput& input) {
  if (!input.profile || !input.profile->arm) return MakeError(ErrorCode::kUnsupported, "this rig has no arm for a hand-eye calibration");
  if (input.views < 4 || input.views > 20) return MakeError(ErrorCode::kInvalidArgument, "views must be within 4..20");
  if (!std::isfinite(input.angle_deg) || input.angle_deg < 3.0 || input.angle_deg > 40.0) {
    return MakeError(ErrorCode::kInvalidArgument, "angle_deg must be within 3..40");
  }
  const robot::ArmMount& mount = *input.profile->arm;
  const robot::ControllerProfile* controller = input.profile->FindController(mount.controller);
  if (controller == nullptr) return MakeError(ErrorCode::kNotFound, "the rig has no controller '" + mount.controller + "'");
  auto arm = robot::ArmKinematics::Create(mount.arm);
  if (!arm.ok()) return arm.error();

  // The board at the start, from the first view.
  auto found = calibration::DetectChessboard(input.first_image, input.board);
  if (!found.ok()) return found.error();
  if (!found->found) return MakeError(ErrorCode::kFailedPrecondition, "the board is not wholly in view at the start pose: move the arm so the camera sees it");
  const calibration::BoardObservation first =
      calibration::BoardObservation::FromCorners("start", input.first_image.size(), found->corners, input.board);
  auto camera_from_board = calibration::EstimateBoardPose(input.model, first);
  if (!camera_from_board.ok()) return camera_from_board.error();
  const Rigid3 base_from_camera = NominalBaseFromCamera(*input.profile, input.camera, input.gantry);
  const Rigid3 base_from_flange = arm->FlangePose(input.start);
  HandEyePlan plan;
  plan.nominal_flange_from_board = base_from_flange.Inverse() * base_from_camera * *camera_from_board;
  const Rigid3 flange_from_tool = base_from_flange.Inverse() * arm->Forward(input.start);
  const Eigen::Vector3d centre_in_board((input.board.cols - 1) * input.board.square_mm / 2.0,
                                        (input.board.rows - 1) * input.board.square_mm / 2.0, 0.0);
  const Eigen::Vector3d pivot = base_from_flange * (plan.nominal_flange_from_board * centre_in_board);

  if (const std::string outside = OutsideSoftLimits(input.start, mount, *controller); !outside.empty()) {
    return MakeError(ErrorCode::kFailedPrecondition, "the start pose: " + outside);
  }
  auto start_line = robot::JointMoveLine(input.start, mount, *controller, input.feed_deg_min);
  if (!start_line.ok()) return MakeError(ErrorCode::kFailedPrecondition, "the start pose: " + start_line.error().message);
  plan.poses.push_back(input.start);
  plan.lines.push_back(*start_line);

  // Turns about the camera's axes through the board's centre: about x and y (the board tilts),
  // about the viewing axis (it rolls), and diagonals; larger ones last.
  const double a = input.angle_deg;
  const std::vector<std::pair<Eigen::Vector3d, double>> turns = {
      {Eigen::Vector3d::UnitX(), a},  {Eigen::Vector3d::UnitY(), a},       {Eigen::Vector3d::UnitX(), -a},
      {Eigen::Vector3d::UnitY(), -a}, {Eigen::Vector3d::UnitZ(), 2 * a},   {Eigen::Vector3d(1, 1, 0), a},
      {Eigen::Vector3d(1, -1, 0), a}, {Eigen::Vector3d::UnitZ(), -2 * a},  {Eigen::Vector3d(1, 1, 0), -a},
      {Eigen::Vector3d(1, -1, 0), -a}, {Eigen::Vector3d(1, 0, 1), 1.5 * a}, {Eigen::Vector3d(0, 1, 1), -1.5 * a},
      {Eigen::Vector3d(1, 0, -1), 1.5 * a}, {Eigen::Vector3d(0, 1, -1), -1.5 * a}, {Eigen::Vector3d::UnitX(), 1.6 * a},
      {Eigen::Vector3d::UnitY(), -1.6 * a}, {Eigen::Vector3d::UnitX(), -1.6 * a}, {Eigen::Vector3d::UnitY(), 1.6 * a},
      {Eigen::Vector3d(1, 1, 1), a},  {Eigen::Vector3d(1, -1, 1), -a}};
  for (const auto& [axis_in_camera, angle_deg] : turns) {
    if (static_cast<int>(plan.poses.size()) >= input.views) break;
    auto whole = [](double v) { return std::to_string(static_cast<int>(std::lround(v))); };
    const std::string name = "turn " + whole(angle_deg) + " deg about camera (" + whole(axis_in_camera.x()) + " " +
                             whole(axis_in_camera.y()) + " " + whole(axis_in_camera.z()) + ")";
    const Eigen::Vector3d axis = base_from_camera.RotationMatrix() * axis_in_camera.normalized();
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(angle_deg * M_PI / 180.0, axis).toRotationMatrix();
    const Rigid3 about_pivot(turn, pivot - turn * pivot);
    const Rigid3 target_flange = about_pivot * base_from_flange;
    auto solved = arm->Solve(target_flange * flange_from_tool, input.start);
    if (!solved.ok()) {
      plan.rejected.push_back(name + ": " + solved.error().message);
      continue;
    }
    if (solved->distance_to_seed > kMaxJointChangeRad) {
      plan.rejected.push_back(name + ": a joint would turn more than 90 deg");
      continue;
    }
    if (!arm->WithinLimits(solved->q)) {
      plan.rejected.push_back(name + ": outside the joint limits");
      continue;
    }
    if (const std::string outside = OutsideSoftLimits(solved->q, mount, *controller); !outside.empty()) {
      plan.rejected.push_back(name + ": " + outside);
      continue;
    }
    auto line = robot::JointMoveLine(solved->q, mount, *controller, input.feed_deg_min);
    if (!line.ok()) {
      plan.rejected.push_back(name + ": " + line.error().message);
      continue;
    }
    const Rigid3 predicted = base_from_camera.Inverse() * arm->FlangePose(solved->q) * plan.nominal_flange_from_board;
    const std::string unseen = Unseen(input, predicted);
    if (!unseen.empty()) {
      plan.rejected.push_back(name + ": " + unseen);
      continue;
    }
    plan.poses.push_back(solved->q);
    plan.lines.push_back(*line);
  }
  if (plan.poses.size() < 4) {
    std::string why;
    for (const auto& r : plan.rejected) why += (why.empty() ? "" : "; ") + r;
    return MakeError(ErrorCode::kUnreachable, "only " + std::to_string(plan.poses.size()) +
                                                   " capture poses keep the board in view inside the limits (" + why + ")");
  }
  return plan;
}

}  // namespace anthesis::gui
