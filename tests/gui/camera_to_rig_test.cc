// The calibration wizard's camera-to-rig step off-screen on the simulated harvester: the wizard
// drives the gantry (GRBL emulator on a real pty, real serial driver) through its capture poses,
// and the solved camera-to-gantry rotation matches the rig profile's mounting; the result is on
// screen (the last view with its corners) and saved.
#include <fstream>
#include <sstream>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "robot/rig_profile.h"
#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

bool Refused(const nlohmann::json& dump, const std::string& action, const std::string& words) {
  for (const auto& a : dump["actions"]) {
    if (a["action"] == action && !a["ok"].get<bool>() && a["error"].get<std::string>().find(words) != std::string::npos) return true;
  }
  return false;
}

TEST(GuiCameraToRig, DrivesTheEmulatedGantryThroughThePosesAndSolvesCameraToGantry) {
  ANTHESIS_REQUIRE_XVFB();
  const std::filesystem::path rig = SourceDir() / "resources" / "rigs" / "harvester.yaml";
  const std::filesystem::path save_dir = MakeTempDir("gui-rig-save");
  auto profile = robot::LoadRigProfile(rig);
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  const robot::CameraProfile* left = profile->FindCamera("left");
  ASSERT_NE(left, nullptr);
  // The fixed camera's board rides on the carriage: its origin in carriage coordinates is typed
  // (as measured on the carriage); the touch-off is refused for it with the reason.
  const Eigen::Vector3d origin = SimRigBoardOrigin(*left, {{'X', -2.0}, {'Y', -2.0}, {'Z', -2.0}});
  const std::string typed = GuiScriptWithSaveDir("camera_to_rig.script", save_dir) +
                            "try calib_rig_touch_off\ncalib_rig_origin " + Mm(origin.x()) + " " + Mm(origin.y()) + " " +
                            Mm(origin.z()) + " std_mm=0.2\nexpect calibration_rig.placed == true\nwait_frames 3\nscreenshot placed\n";
  const StationRun run = RunOffscreenText(typed, "camera_to_rig", "--sim-speed 20 --rig " + rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;

  // Refused before homing, for a box beyond the travel, and jogs while the step drives the gantry.
  const auto capturing = ReadJson(run.out_dir / "capturing.json");
  EXPECT_TRUE(Refused(capturing, "calib_rig_run", "home the gantry")) << capturing["actions"].dump();
  EXPECT_TRUE(Refused(capturing, "calib_rig_run", "step_mm must be within")) << capturing["actions"].dump();
  EXPECT_TRUE(Refused(capturing, "jog_step", "camera-to-rig step is driving")) << capturing["actions"].dump();

  const auto solved = ReadJson(run.out_dir / "solved.json");
  const auto& step = solved["calibration_rig"];
  ASSERT_EQ(step["phase"], "done") << step.dump();
  EXPECT_TRUE(step["solved"].get<bool>());
  EXPECT_TRUE(step["board_on_carriage"].get<bool>()) << "the harvester's cameras are fixed to the gantry";
  // Every pose visited: the corners of a 40 mm box inside the travel from the homed corner.
  ASSERT_EQ(step["poses"].size(), 8u);
  EXPECT_EQ(step["visited"], 8);
  ASSERT_EQ(step["per_view"].size(), 8u);
  std::set<std::string> distinct;
  for (const auto& v : step["per_view"]) {
    EXPECT_TRUE(v["board_found"].get<bool>()) << v.dump();
    EXPECT_LT(v["rms_px"].get<double>(), 0.5) << v.dump();
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(v["position_mm"][a].get<double>(), 0.0);
      EXPECT_GE(v["position_mm"][a].get<double>(), -42.5);
    }
    distinct.insert(v["position_mm"].dump());
  }
  EXPECT_EQ(distinct.size(), 8u);
  // The solve: sub-pixel residual, unit travel per mm (the emulator moves what it is told), square axes.
  EXPECT_LT(step["rms_px"].get<double>(), 0.3);
  EXPECT_LT(step["linear_fit_rms_mm"].get<double>(), 0.5);
  for (int a = 0; a < 3; ++a) {
    EXPECT_TRUE(step["axis_moved"][a].get<bool>());
    EXPECT_NEAR(step["axis_scale"][a].get<double>(), 1.0, 0.01) << a;
  }
  EXPECT_NEAR(step["axis_angles_deg"]["xy"].get<double>(), 90.0, 0.5);
  // camera_from_gantry against the profile's mounting (the simulated board's truth).
  const Eigen::Quaterniond truth = left->camera_from_mount.rotation;
  const auto& q = step["camera_from_gantry"]["quaternion_wxyz"];
  const Eigen::Quaterniond solved_q(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
  EXPECT_LT(solved_q.angularDistance(truth) * 180.0 / M_PI, 0.2);
  // The gantry went back to where the step started.
  for (const char* axis : {"X", "Y", "Z"}) EXPECT_NEAR(solved["rig"]["gantry"]["axes"][axis]["position"].get<double>(), -2.0, 0.01);

  // On screen: the last view with its detected corners drawn, in the wizard's section.
  const cv::Mat png = ReadPng(run.out_dir / "solved.png");
  const cv::Mat view = Crop(png, solved["ui"]["calibration"]["rig_view_rect"]);
  ASSERT_GT(view.cols * view.rows, 80 * 60);
  EXPECT_GT(ColouredShare(view), 0.01) << "no corner markers on the camera-to-rig view";
  EXPECT_GT(Contrast(view), 20.0);

  // Saved, with the same numbers.
  std::ifstream saved(save_dir / "camera_to_gantry.json");
  ASSERT_TRUE(saved.good());
  const nlohmann::json file = nlohmann::json::parse(saved);
  EXPECT_DOUBLE_EQ(file["rms_px"].get<double>(), step["rms_px"].get<double>());
  EXPECT_EQ(file["per_view"].size(), 8u);

  // With the typed origin: the fixed camera's place on the frame against the profile's.
  const auto placed = ReadJson(run.out_dir / "placed.json");
  EXPECT_TRUE(Refused(placed, "calib_rig_touch_off", "type it")) << placed["actions"].dump();
  const auto& mount = placed["calibration_rig"]["gantry_from_camera"];
  ASSERT_TRUE(mount.is_object()) << placed["calibration_rig"].dump();
  const Eigen::Vector3d truth_position = left->camera_from_mount.Inverse().translation;
  for (int a = 0; a < 3; ++a) {
    const double error = mount["translation_mm"][a].get<double>() - truth_position(a);
    const double sd = mount["translation_std_mm"][a].get<double>();
    std::printf("fixed camera axis %d: error %.3f mm, std %.3f mm\n", a, error, sd);
    EXPECT_LT(std::abs(error), 1.0) << a;
    EXPECT_LT(std::abs(error), 3.0 * sd) << a;
  }
}

}  // namespace
}  // namespace anthesis::testing
