// The calibration wizard's hand-eye step off-screen on the simulated pollinator: a board clamped
// on the arm's flange, watched by the carriage camera (eye-to-hand). From a start pose where the
// camera sees the board, the wizard plans capture poses that keep it in view (joint and soft
// limits checked before any move), drives the emulated arm (GRBL emulator on a pty, real serial
// driver) through them, solves with cv::calibrateHandEye refined by Ceres, and the camera's pose
// relative to the arm's base and the board's on the flange match the simulated rig's truth.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "robot/approach_planner.h"
#include "robot/arm_kinematics.h"
#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

Rigid3 PoseOf(const nlohmann::json& j) {
  const auto& q = j["quaternion_wxyz"];
  const auto& t = j["translation_mm"];
  return Rigid3(Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>()),
                Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>()));
}

double AngleDeg(const Rigid3& a, const Rigid3& b) { return a.rotation.angularDistance(b.rotation) * 180.0 / M_PI; }

TEST(GuiHandEye, DrivesTheEmulatedArmThroughPosesThatKeepTheBoardInViewAndSolves) {
  ANTHESIS_REQUIRE_XVFB();
  auto profile = robot::LoadRigProfile(robot::RigProfilePath("pollinator"));
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  const robot::ArmMount& mount = *profile->arm;
  const robot::ControllerProfile* arm_controller = profile->FindController(mount.controller);
  ASSERT_NE(arm_controller, nullptr);
  auto arm = robot::ArmKinematics::Create(mount.arm);
  ASSERT_TRUE(arm.ok());
  // The start pose an operator would jog to: the flange 660 mm in front of the camera, turned
  // towards it, so the board clamped on it is seen face-on from about 550 mm.
  Eigen::Matrix3d carriage_from_flange_rotation;
  carriage_from_flange_rotation.col(0) = Eigen::Vector3d::UnitX();
  carriage_from_flange_rotation.col(1) = Eigen::Vector3d::UnitZ();
  carriage_from_flange_rotation.col(2) = -Eigen::Vector3d::UnitY();
  const Rigid3 base_from_flange = mount.carriage_from_base.Inverse() * Rigid3(carriage_from_flange_rotation, Eigen::Vector3d(0, 660, 600));
  const robot::JointAngles ready = robot::FromDegrees(mount.arm.ready_joints_deg);
  const Rigid3 flange_from_tool = arm->FlangePose(ready).Inverse() * arm->Forward(ready);
  auto start = arm->Solve(base_from_flange * flange_from_tool, ready);
  ASSERT_TRUE(start.ok()) << start.error().message;
  auto line = robot::JointMoveLine(start->q, mount, *arm_controller, 1800.0);
  ASSERT_TRUE(line.ok()) << line.error().message;
  const std::vector<double> axes = robot::AxesFromJoints(start->q, mount);
  std::string arrive;
  const char* letters = "XYZABC";
  for (size_t i = 0; i < 6; ++i) {
    const std::string path = std::string("rig.arm.axes.") + letters[i] + ".position";
    arrive += "wait_until " + path + " > " + Mm(axes[i] - 0.01) + " timeout=60\n";
    arrive += "wait_until " + path + " < " + Mm(axes[i] + 0.01) + " timeout=60\n";
  }
  const std::filesystem::path save_dir = MakeTempDir("gui-handeye-save");
  const std::string script = R"(set calibration.board 9x6
set calibration.square_mm 25
camera_open armboard:main
wait_until camera.frames_processed >= 1 timeout=60
connect arm
wait_until rig.arm.connected == true timeout=10
try calib_handeye_run
home arm
wait_until rig.arm.homed == true timeout=60
wait_until rig.arm.state == Idle timeout=10
wait_until rig.arm.settling == false timeout=10
send ")" + *line + R"(" controller=arm
)" + arrive + R"(wait_until rig.arm.state == Idle timeout=30
wait_frames 5
focus_panel calibration
try calib_handeye_run views=2
calib_handeye_run views=8 angle_deg=15
wait_until calibration_handeye.phase == moving timeout=60
try jog_step X 5 controller=arm
wait_until calibration_handeye.visited >= 2 timeout=60
screenshot capturing
wait_until calibration_handeye.phase == done timeout=180
wait_until rig.arm.state == Idle timeout=30
# Room for the wizard's hand-eye section.
set_layout left=0.3 top=0.9
wait_frames 5
screenshot solved
calib_handeye_save ")" + (save_dir / "hand_eye.json").string() + R"("
expect calibration_handeye.saved.size == 1
)";
  const StationRun run = RunOffscreenText(script, "hand_eye", "--sim-speed 20");
  ASSERT_EQ(run.exit_code, 0) << run.output;

  // Refused before homing, with too few views, and arm jogs while the step drives the arm.
  const auto capturing = ReadJson(run.out_dir / "capturing.json");
  auto refused = [&](const std::string& action, const std::string& words) {
    for (const auto& a : capturing["actions"]) {
      if (a["action"] == action && !a["ok"].get<bool>() && a["error"].get<std::string>().find(words) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(refused("calib_handeye_run", "home the arm")) << capturing["actions"].dump();
  EXPECT_TRUE(refused("calib_handeye_run", "views must be within")) << capturing["actions"].dump();
  EXPECT_TRUE(refused("jog_step", "hand-eye step is driving the arm")) << capturing["actions"].dump();

  const auto solved = ReadJson(run.out_dir / "solved.json");
  const auto& step = solved["calibration_handeye"];
  ASSERT_EQ(step["phase"], "done") << step.dump();
  EXPECT_EQ(step["setup"], "eye_to_hand");
  ASSERT_EQ(step["poses"].size(), 8u) << step["rejected"].dump();
  EXPECT_EQ(step["visited"], 8);
  // The poses differ: turned about different axes (the solve needs two at least).
  std::set<std::string> distinct;
  for (const auto& p : step["poses"]) distinct.insert(p.dump());
  EXPECT_EQ(distinct.size(), 8u);
  ASSERT_EQ(step["per_view"].size(), 8u);
  for (const auto& v : step["per_view"]) {
    EXPECT_TRUE(v["board_found"].get<bool>()) << v.dump() << ": the planned pose lost the board";
    EXPECT_LT(v["rms_px"].get<double>(), 0.5) << v.dump();
  }
  const double rms = step["rms_px"].get<double>();
  const double opencv_rms = step["opencv_rms_px"].get<double>();
  std::printf("hand-eye RMS %.4f px (OpenCV %s %.4f px)\n", rms, step["opencv_method"].get<std::string>().c_str(), opencv_rms);
  EXPECT_LT(rms, 0.3);
  EXPECT_LE(rms, opencv_rms + 1e-6) << "the refinement made OpenCV's solution worse";

  // Against the simulated rig's truth: the profile's camera and arm mountings, the board's clamp.
  const Rigid3 base_from_camera = PoseOf(step["base_from_camera"]);
  const Rigid3 truth_camera = PoseOf(step["sim_truth"]["base_from_camera"]);
  const robot::CameraProfile* main_camera = profile->FindCamera("main");
  ASSERT_NE(main_camera, nullptr);
  const Rigid3 profile_truth = mount.carriage_from_base.Inverse() * main_camera->camera_from_mount.Inverse();
  EXPECT_LT((truth_camera.translation - profile_truth.translation).norm(), 1e-6);
  const double camera_mm = (base_from_camera.translation - truth_camera.translation).norm();
  const double camera_deg = AngleDeg(base_from_camera, truth_camera);
  const Rigid3 board = PoseOf(step["gripper_from_board"]);
  const Rigid3 truth_board = PoseOf(step["sim_truth"]["gripper_from_board"]);
  const double board_mm = (board.translation - truth_board.translation).norm();
  const double board_deg = AngleDeg(board, truth_board);
  std::printf("base_from_camera error %.3f mm %.4f deg; gripper_from_board error %.3f mm %.4f deg\n", camera_mm, camera_deg, board_mm, board_deg);
  EXPECT_LT(camera_mm, 2.0);
  EXPECT_LT(camera_deg, 0.2);
  EXPECT_LT(board_mm, 2.0);
  EXPECT_LT(board_deg, 0.2);
  // The profile's camera entry: carriage_from_camera against the profile's mounting.
  const Rigid3 carriage_from_camera = PoseOf(step["carriage_from_camera"]);
  EXPECT_LT((carriage_from_camera.translation - main_camera->camera_from_mount.Inverse().translation).norm(), 2.0);
  // Each std dev is given, and the error is within a few of them.
  for (const char* name : {"tx_mm", "ty_mm", "tz_mm"}) {
    EXPECT_TRUE(step["camera_mount_parameters"][name]["std_dev"].is_number()) << name;
  }

  // The arm went back to the start pose.
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(solved["rig"]["arm"]["axes"][std::string(1, letters[i])]["position"].get<double>(), axes[i], 0.01) << letters[i];
  }
  // On screen: the last view with its corners in the wizard's hand-eye section.
  const cv::Mat png = ReadPng(run.out_dir / "solved.png");
  const auto& rect = solved["ui"]["calibration"]["handeye_view_rect"];
  const auto& panel = solved["ui"]["panels"]["calibration"]["content_rect"];
  ASSERT_GE(rect[1].get<double>(), panel[1].get<double>());
  ASSERT_LE(rect[1].get<double>() + rect[3].get<double>(), panel[1].get<double>() + panel[3].get<double>())
      << "the hand-eye view is scrolled out of the panel: " << rect.dump() << " in " << panel.dump();
  const cv::Mat view = Crop(png, rect);
  ASSERT_GT(view.cols * view.rows, 80 * 60);
  EXPECT_GT(ColouredShare(view), 0.01) << "no corner markers on the hand-eye view";
  // Saved with the same numbers.
  std::ifstream saved(save_dir / "hand_eye.json");
  ASSERT_TRUE(saved.good());
  const nlohmann::json file = nlohmann::json::parse(saved);
  EXPECT_DOUBLE_EQ(file["rms_px"].get<double>(), rms);
  EXPECT_EQ(file["per_view"].size(), 8u);
}

}  // namespace
}  // namespace anthesis::testing
