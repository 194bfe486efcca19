// The camera-to-rig step's full mounting off-screen: on a gantry whose camera rides on the
// carriage (tests/gui/rigs/carriage_camera.yaml), the wizard drives the emulated gantry through
// its capture poses and solves; then the operator jogs the picking head's tool point onto the
// board's first inner corner and presses "Record board origin": the machine position plus the
// profile's tool offset gives the origin, and with it the camera's position on the carriage,
// checked against the simulated rig's true mounting; saved as JSON and as the profile's camera
// entry.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

Eigen::Vector3d Vec(const nlohmann::json& v) { return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()}; }

TEST(GuiCameraToRig, TouchOffPlacesTheCarriageCameraOnTheCarriage) {
  ANTHESIS_REQUIRE_XVFB();
  const std::filesystem::path rig = SourceDir() / "tests" / "gui" / "rigs" / "carriage_camera.yaml";
  auto profile = robot::LoadRigProfile(rig);
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  const robot::CameraProfile* camera = profile->FindCamera("top");
  ASSERT_NE(camera, nullptr);
  ASSERT_EQ(camera->mount, robot::CameraMount::kCarriage);
  ASSERT_TRUE(profile->end_effector.has_value());
  const Eigen::Vector3d tool = profile->end_effector->carriage_from_tool.translation;

  // The camera opens with the carriage in the middle of the travel; the board is placed for it.
  const gui::AxisPositions open_at = {{'X', -400.0}, {'Y', -400.0}, {'Z', -2.0}};
  const Eigen::Vector3d origin = SimRigBoardOrigin(*camera, open_at);
  // The touch-off: the tool point on the corner, to the 0.1 mm an operator's finest jog step gives.
  Eigen::Vector3d touch = origin - tool;
  for (int a = 0; a < 3; ++a) touch(a) = std::round(touch(a) * 10.0) / 10.0;
  const std::filesystem::path save_dir = MakeTempDir("gui-mount-save");
  const std::string script = R"(set calibration.board 9x6
set calibration.square_mm 25
connect gantry
wait_until rig.gantry.connected == true timeout=10
home gantry
wait_until rig.gantry.homed == true timeout=60
wait_until rig.gantry.state == Idle timeout=10
wait_until rig.gantry.settling == false timeout=10
send "G0 X-400 Y-400"
wait_until rig.gantry.axes.Y.position < -399.995 timeout=60
wait_until rig.gantry.state == Idle timeout=10
camera_open rigboard:top
wait_until camera.frames_processed >= 1 timeout=60
focus_panel calibration
calib_rig_run step_mm=40
wait_until calibration_rig.phase == done timeout=120
wait_until rig.gantry.state == Idle timeout=30
expect calibration_rig.placed == false
try calib_rig_save ")" + (save_dir / "early.yaml").string() + R"("
send "G0 X)" + Mm(touch.x()) + " Y" + Mm(touch.y()) + " Z" + Mm(touch.z()) + R"("
wait_until rig.gantry.axes.Z.position < )" + Mm(touch.z() + 0.005) + R"( timeout=60
wait_until rig.gantry.state == Idle timeout=10
calib_rig_touch_off std_mm=0.5
expect calibration_rig.placed == true
set_layout left=0.3 top=0.9
wait_frames 5
screenshot placed
calib_rig_save ")" + (save_dir / "mount.json").string() + R"("
calib_rig_save ")" + (save_dir / "camera_top.yaml").string() + R"("
expect calibration_rig.saved.size == 2
)";
  const StationRun run = RunOffscreenText(script, "camera_mounting", "--sim-speed 20 --rig " + rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto placed = ReadJson(run.out_dir / "placed.json");
  const auto& step = placed["calibration_rig"];
  ASSERT_EQ(step["phase"], "done") << step.dump();
  EXPECT_FALSE(step["board_on_carriage"].get<bool>());
  EXPECT_EQ(step["mount_key"], "carriage_from_camera");
  // Saving the profile entry before the origin was known was refused with the reason.
  bool refused = false;
  for (const auto& a : placed["actions"]) {
    refused = refused || (a["action"] == "calib_rig_save" && !a["ok"].get<bool>() &&
                          a["error"].get<std::string>().find("board origin") != std::string::npos);
  }
  EXPECT_TRUE(refused);

  // The recorded origin: the touch-off position plus the tool offset, within the jog's rounding
  // of the sim's true corner (which the dump also reports).
  const Eigen::Vector3d recorded = Vec(step["board_origin_in_gantry_mm"]);
  EXPECT_LT((recorded - (touch + tool)).norm(), 0.01) << step["board_origin_from"];
  EXPECT_LT((recorded - origin).norm(), 0.09);
  EXPECT_LT((Vec(step["sim_truth"]["board_origin_mm"]) - origin).norm(), 1e-6);

  // The camera's mounting on the carriage against the profile's (what the renderer used).
  const Rigid3 truth = camera->camera_from_mount.Inverse();  // carriage_from_camera
  const auto& mount = step["carriage_from_camera"];
  const Eigen::Vector3d position = Vec(mount["translation_mm"]);
  const Eigen::Vector3d sd = Vec(mount["translation_std_mm"]);
  const Eigen::Vector3d error = position - truth.translation;
  std::printf("camera position %.3f %.3f %.3f mm, truth %.3f %.3f %.3f, error %.3f %.3f %.3f (|%.3f|), std %.3f %.3f %.3f\n",
              position.x(), position.y(), position.z(), truth.translation.x(), truth.translation.y(), truth.translation.z(),
              error.x(), error.y(), error.z(), error.norm(), sd.x(), sd.y(), sd.z());
  // Bound: the touch-off's 0.5 mm (as entered) dominates the std devs; 3 sigma of it per axis,
  // and the error must also be within 3 of the reported std devs (honest uncertainties).
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(std::abs(error(a)), 1.5) << a;
    EXPECT_LT(std::abs(error(a)), 3.0 * sd(a)) << a;
    EXPECT_GT(sd(a), 0.5 - 1e-6) << "the touch-off's own uncertainty is part of it";
  }
  const auto& m = mount["rotation_matrix"];
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = m[i][j].get<double>();
  }
  EXPECT_LT(Eigen::Quaterniond(r).angularDistance(truth.rotation) * 180.0 / M_PI, 0.2);

  // On screen: the wizard's camera-to-rig section with the last view and its corners.
  const cv::Mat png = ReadPng(run.out_dir / "placed.png");
  const auto& rect = placed["ui"]["calibration"]["rig_view_rect"];
  const auto& panel = placed["ui"]["panels"]["calibration"]["content_rect"];
  ASSERT_LE(rect[1].get<double>() + rect[3].get<double>(), panel[1].get<double>() + panel[3].get<double>()) << rect.dump();
  EXPECT_GT(ColouredShare(Crop(png, rect)), 0.01) << "no corner markers on the camera-to-rig view";
  const cv::Mat section = Crop(png, placed["ui"]["calibration"]["rig_rect"]);
  ASSERT_GT(section.cols * section.rows, 200 * 100);
  EXPECT_GT(Contrast(section), 10.0);

  // Saved: the JSON has the same mounting, and the profile entry loads as a rig profile camera.
  std::ifstream json_file(save_dir / "mount.json");
  ASSERT_TRUE(json_file.good());
  const nlohmann::json saved = nlohmann::json::parse(json_file);
  EXPECT_LT((Vec(saved["carriage_from_camera"]["translation_mm"]) - position).norm(), 1e-9);
  const YAML::Node entry = YAML::LoadFile((save_dir / "camera_top.yaml").string());
  ASSERT_TRUE(entry.IsSequence());
  EXPECT_EQ(entry[0]["name"].as<std::string>(), "top");
  const YAML::Node t = entry[0]["carriage_from_camera"]["translation_mm"];
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(t[a].as<double>(), position(a), 1e-6);
  // The entry replaces the camera in the profile and the loader takes it.
  std::ifstream profile_in(rig);
  std::string text((std::istreambuf_iterator<char>(profile_in)), std::istreambuf_iterator<char>());
  const size_t cameras = text.find("cameras:");
  const size_t picking = text.find("picking:");
  ASSERT_NE(cameras, std::string::npos);
  ASSERT_NE(picking, std::string::npos);
  std::ifstream entry_in(save_dir / "camera_top.yaml");
  std::string entry_text((std::istreambuf_iterator<char>(entry_in)), std::istreambuf_iterator<char>());
  const std::string replaced = text.substr(0, cameras) + "cameras:\n" + entry_text + "\n" + text.substr(picking);
  auto reloaded = robot::ParseRigProfile(replaced, rig.parent_path(), "replaced");
  ASSERT_TRUE(reloaded.ok()) << reloaded.error().message << "\n" << entry_text;
  EXPECT_LT((reloaded->FindCamera("top")->camera_from_mount.Inverse().translation - position).norm(), 1e-6);
}

}  // namespace
}  // namespace anthesis::testing
