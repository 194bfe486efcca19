// `anthesis arm --port P [--rig PROFILE] status|home|unlock|jog X5|move X.. (joint degrees)|
// pose x y z rx ry rz|reset|settings`: the 6-axis GRBL arm from the command line. Joints are the
// controller's axes X Y Z A B C in degrees (joint i = sign * axis + offset, from the profile);
// `pose` solves the inverse kinematics of the tool (the nozzle) from the current joints.
#include <cmath>
#include <iostream>

#include <Eigen/Geometry>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/rig_cli.h"
#include "robot/approach_planner.h"
#include "robot/arm_kinematics.h"

namespace anthesis::cli {

namespace {

constexpr double kDeg = M_PI / 180.0;

// An unreachable pose is a wrong argument (exit 2), like a target outside the soft limits.
robot::IkSolution SolveOrFail(const std::string& command, const robot::ArmKinematics& arm, const Rigid3& target,
                              const robot::JointAngles& seed) {
  auto s = arm.Solve(target, seed);
  if (!s.ok()) {
    Fail(command, MakeError(s.error().code == ErrorCode::kUnreachable ? ErrorCode::kInvalidArgument : s.error().code,
                            "pose: " + s.error().message));
  }
  return *s;
}

std::vector<double> Numbers(const std::string& command, const std::vector<std::string>& words, size_t count,
                            const std::string& what) {
  if (words.size() != count) {
    Fail(command, MakeError(ErrorCode::kInvalidArgument, what + " needs " + std::to_string(count) + " numbers"));
  }
  std::vector<double> out;
  for (const auto& w : words) {
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (w.empty() || *end != '\0' || !std::isfinite(v)) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, "bad number '" + w + "' for " + what));
    }
    out.push_back(v);
  }
  return out;
}

// Tool pose x y z (mm) and roll/pitch/yaw (deg, R = Rz(yaw) Ry(pitch) Rx(roll)) in the arm base.
Rigid3 PoseFromWords(const std::vector<double>& v) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(v[5] * kDeg, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(v[4] * kDeg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(v[3] * kDeg, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return Rigid3(r, Eigen::Vector3d(v[0], v[1], v[2]));
}

nlohmann::json PoseJson(const Rigid3& pose) {
  const Eigen::Vector3d ypr = pose.RotationMatrix().eulerAngles(2, 1, 0) / kDeg;
  return {{"x_mm", pose.translation.x()}, {"y_mm", pose.translation.y()}, {"z_mm", pose.translation.z()},
          {"roll_deg", ypr[2]}, {"pitch_deg", ypr[1]}, {"yaw_deg", ypr[0]}};
}

void PrintJoints(const char* label, const robot::JointAngles& q) {
  const robot::JointAngles d = robot::ToDegrees(q);
  std::printf("%-9s %.3f %.3f %.3f %.3f %.3f %.3f deg\n", label, d[0], d[1], d[2], d[3], d[4], d[5]);
}

}  // namespace

void RegisterArmCommand(CLI::App& app) {
  auto o = std::make_shared<MachineCommandOptions>();
  auto* cmd = app.add_subcommand("arm", "Drive a 6-axis GRBL arm: status, home, unlock, jog, move, pose, reset, settings");
  AddMachineOptions(cmd, *o,
                    "status | home | unlock | jog X5 [B-10 ...] (joint degrees, relative) | move X.. Y.. "
                    "(joint degrees) or move j1 j2 j3 j4 j5 j6 | pose x y z rx ry rz (mm, deg) | reset | settings");
  cmd->add_flag("--dry-run", o->dry_run, "pose: solve and print the joints without moving (no --port needed)");
  cmd->callback([o] {
    const std::string name = "arm";
    const std::string& action = o->action;
    static const std::vector<std::string> known = {"status", "home", "unlock", "jog", "move", "pose", "reset", "settings"};
    if (std::find(known.begin(), known.end(), action) == known.end()) {
      Fail(name, MakeError(ErrorCode::kInvalidArgument,
                           "unknown action '" + action + "' (status, home, unlock, jog, move, pose, reset, settings)"));
    }
    // The arm's kinematics come from the rig profile (pollinator by default).
    const robot::RigProfile rig = OrFail(name, robot::LoadRigProfile(robot::RigProfilePath(o->rig.empty() ? "pollinator" : o->rig)));
    if (!rig.arm) Fail(name, MakeError(ErrorCode::kInvalidArgument, "rig '" + rig.name + "' has no arm"));
    const robot::ArmKinematics kinematics = OrFail(name, robot::ArmKinematics::Create(rig.arm->arm));
    if (action == "pose" && o->dry_run) {
      const Rigid3 target = PoseFromWords(Numbers(name, o->words, 6, "pose"));
      const robot::JointAngles seed = robot::FromDegrees(rig.arm->arm.ready_joints_deg);
      const robot::IkSolution s = SolveOrFail(name, kinematics, target, seed);
      if (o->json) {
        std::cout << nlohmann::json{{"joints_deg", robot::ToDegrees(s.q)},
                                    {"position_error_mm", s.position_error_mm},
                                    {"orientation_error_deg", s.orientation_error_rad / kDeg},
                                    {"manipulability", s.manipulability}}
                         .dump(2)
                  << '\n';
      } else {
        PrintJoints("joints", s.q);
        std::printf("error     %.2e mm, %.2e deg\n", s.position_error_mm, s.orientation_error_rad / kDeg);
      }
      return;
    }
    MachineConnection c = ConnectMachine(name, *o, robot::ControllerRole::kArm);
    robot::GrblClient& client = *c.client;
    auto current_joints = [&] {
      return robot::JointsFromAxes(client.Snapshot().mpos, *c.rig->arm);
    };
    if (action == "status") {
      const robot::MachineSnapshot s = client.Snapshot();
      const robot::JointAngles q = current_joints();
      if (o->json) {
        nlohmann::json j = SnapshotJson(s, c.controller);
        j["joints_deg"] = robot::ToDegrees(q);
        j["tool_in_base"] = PoseJson(kinematics.Forward(q));
        std::cout << j.dump(2) << '\n';
      } else {
        PrintSnapshot(s, c.controller);
        PrintJoints("joints", q);
        const Rigid3 tool = kinematics.Forward(q);
        std::printf("tool      x=%.2f y=%.2f z=%.2f mm (arm base)\n", tool.translation.x(), tool.translation.y(),
                    tool.translation.z());
      }
      return;
    }
    if (RunCommonAction(name, *o, c)) return;
    PrepareForMotion(name, *o, c);
    robot::CommandFuture sent;
    double distance = 0.0;
    if (action == "pose") {
      const Rigid3 target = PoseFromWords(Numbers(name, o->words, 6, "pose"));
      const robot::JointAngles seed = current_joints();
      const robot::IkSolution s = SolveOrFail(name, kinematics, target, seed);
      PrintJoints("joints", s.q);
      const std::vector<double> axes = robot::AxesFromJoints(s.q, *c.rig->arm);
      std::map<char, double> words;
      for (int i = 0; i < 6; ++i) words[c.controller.axes[i].letter] = axes[i];
      distance = s.distance_to_seed / kDeg;
      sent = client.MoveTo(words, o->feed);
    } else if (action == "move" && o->words.size() == 6 && std::isdigit(static_cast<unsigned char>(o->words[0].back()))
               && !std::isalpha(static_cast<unsigned char>(o->words[0][0]))) {
      const std::vector<double> joints = Numbers(name, o->words, 6, "move");
      std::map<char, double> words;
      for (int i = 0; i < 6; ++i) words[c.controller.axes[i].letter] = joints[i];
      distance = 360.0;
      sent = client.MoveTo(words, o->feed);
    } else {
      const std::map<char, double> words = ParseAxisWords(name, o->words, c.controller);
      distance = 360.0;
      sent = action == "jog" ? client.JogStep(words, o->feed) : client.MoveTo(words, o->feed);
    }
    AwaitOrFail(name, sent, 5000);
    WaitIdleOrFail(name, client, MoveTimeoutMs(*o, c.controller, distance,
                                                action == "jog" && o->feed <= 0 ? c.controller.jog.max_rate : o->feed));
    const robot::JointAngles q = current_joints();
    if (o->json) {
      nlohmann::json j = SnapshotJson(client.Snapshot(), c.controller);
      j["joints_deg"] = robot::ToDegrees(q);
      j["tool_in_base"] = PoseJson(kinematics.Forward(q));
      std::cout << j.dump(2) << '\n';
    } else {
      PrintSnapshot(client.Snapshot(), c.controller);
      PrintJoints("joints", q);
    }
  });
}

}  // namespace anthesis::cli
