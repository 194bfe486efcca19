#include "robot/rig_profile.h"

#include <fstream>
#include <regex>

#include <gtest/gtest.h>

#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

namespace fs = std::filesystem;

fs::path Resources() { return testing::SourceDir() / "resources"; }

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The harvester profile with one substitution applied (the test's malformation).
Expected<RigProfile> HarvesterWith(const std::string& pattern, const std::string& replacement) {
  std::string text = ReadText(Resources() / "rigs" / "harvester.yaml");
  const std::string changed = std::regex_replace(text, std::regex(pattern), replacement,
                                                 std::regex_constants::format_first_only);
  EXPECT_NE(changed, text) << "pattern not found: " << pattern;
  return ParseRigProfile(changed, Resources() / "rigs", "harvester.yaml");
}

TEST(RigProfile, LoadsTheHarvester) {
  auto rig = LoadRigProfile(Resources() / "rigs" / "harvester.yaml");
  ASSERT_TRUE(rig.ok()) << rig.error().ToString();
  EXPECT_EQ(rig->name, "harvester");
  const ControllerProfile* gantry = rig->FindController("gantry");
  ASSERT_NE(gantry, nullptr);
  EXPECT_EQ(gantry->role, ControllerRole::kGantry);
  ASSERT_EQ(gantry->axes.size(), 3u);
  EXPECT_EQ(gantry->axes[2].letter, 'Z');
  EXPECT_DOUBLE_EQ(gantry->axes[0].min, -1200.0);
  EXPECT_DOUBLE_EQ(gantry->axes[0].max, 0.0);
  EXPECT_DOUBLE_EQ(gantry->axes[0].HomePosition(gantry->homing.pulloff), -2.0);
  EXPECT_EQ(gantry->rx_buffer_bytes, 128);
  ASSERT_TRUE(rig->end_effector.has_value());
  EXPECT_EQ(rig->end_effector->kind, "picking_head");
  EXPECT_EQ(rig->end_effector->actions.at("claws_close").front(), "M3 S1000");
  EXPECT_EQ(rig->end_effector->sequences.at("grip").size(), 5u);
  EXPECT_NEAR(rig->end_effector->carriage_from_tool.translation.z(), -180.0, 1e-12);

  ASSERT_EQ(rig->cameras.size(), 2u);
  const CameraProfile* left = rig->FindCamera("left");
  ASSERT_NE(left, nullptr);
  EXPECT_EQ(left->mount, CameraMount::kGantry);
  ASSERT_TRUE(left->intrinsics.has_value());
  EXPECT_DOUBLE_EQ(left->intrinsics->fx, 640.0);
  EXPECT_EQ(left->intrinsics->width, 640);
  ASSERT_TRUE(rig->stereo.has_value());
  EXPECT_DOUBLE_EQ(rig->stereo->baseline_mm, 48.49);
  auto right_from_left = rig->RightFromLeft();
  ASSERT_TRUE(right_from_left.ok());
  // The right camera sits 48.49 mm along the left camera's +x: a point at the left centre is at
  // x = -48.49 in the right camera.
  EXPECT_NEAR(right_from_left->translation.x(), -48.49, 1e-9);
  EXPECT_NEAR(right_from_left->translation.y(), 0.0, 1e-9);
  EXPECT_NEAR(right_from_left->rotation.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-12);
  // Looking down: the gantry's -Z is the camera's +z.
  const Eigen::Vector3d below = left->camera_from_mount * Eigen::Vector3d(-624.245, -400.0, -100.0);
  EXPECT_NEAR(below.z(), 250.0, 1e-9);
  EXPECT_NEAR(below.x(), 0.0, 1e-9);
}

TEST(RigProfile, LoadsThePollinatorWithItsArm) {
  auto rig = LoadRigProfile(RigProfilePath("pollinator"));
  ASSERT_TRUE(rig.ok()) << rig.error().ToString();
  ASSERT_TRUE(rig->arm.has_value());
  EXPECT_EQ(rig->arm->arm.ik, IkKind::kUrAnalytic);
  EXPECT_DOUBLE_EQ(rig->arm->arm.joints[1].a_mm, -425.0);
  EXPECT_DOUBLE_EQ(rig->arm->arm.flange_from_tool.translation.z(), 120.0);
  const ControllerProfile* arm = rig->FindController("arm");
  ASSERT_NE(arm, nullptr);
  ASSERT_EQ(arm->axes.size(), 6u);
  // The arm controller's soft limits come from the joint limits.
  EXPECT_DOUBLE_EQ(arm->axes[1].min, -180.0);
  EXPECT_DOUBLE_EQ(arm->axes[1].max, 0.0);
  EXPECT_EQ(arm->axes[5].letter, 'C');
  EXPECT_EQ(arm->flavour, GrblFlavour::kGrblHal);
  ASSERT_TRUE(rig->end_effector.has_value());
  EXPECT_DOUBLE_EQ(rig->end_effector->parameters.at("pulse_s"), 0.25);
  const CameraProfile* main = rig->FindCamera("main");
  ASSERT_NE(main, nullptr);
  EXPECT_EQ(main->mount, CameraMount::kCarriage);
  ASSERT_TRUE(main->intrinsics.has_value());
  EXPECT_DOUBLE_EQ(main->intrinsics->fx, 833.42);
  EXPECT_EQ(main->intrinsics->distortion.size(), 5u);
  // Camera looks along the carriage's +Y.
  const Eigen::Vector3d ahead = main->camera_from_mount * Eigen::Vector3d(0.0, 350.0, 600.0);
  EXPECT_NEAR(ahead.z(), 300.0, 1e-9);
  EXPECT_NEAR(ahead.norm(), 300.0, 1e-9);
  ASSERT_TRUE(rig->pollination.has_value());
  EXPECT_DOUBLE_EQ(rig->pollination->standoff_mm, 40.0);
}

TEST(RigProfile, MissingFileIsNotFound) {
  auto rig = LoadRigProfile("/nonexistent/rig.yaml");
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.error().code, ErrorCode::kNotFound);
  EXPECT_NE(rig.error().message.find("/nonexistent/rig.yaml"), std::string::npos);
}

TEST(RigProfile, MalformedYamlNamesTheLine) {
  auto rig = ParseRigProfile("name: x\ncontrollers: [unclosed\n", "/tmp", "bad.yaml");
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.error().code, ErrorCode::kParseError);
  EXPECT_NE(rig.error().message.find("bad.yaml:"), std::string::npos) << rig.error().message;
}

TEST(RigProfile, NanIsRejectedWithTheFieldPath) {
  auto rig = HarvesterWith("min: -800\\.0", "min: .nan");
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.error().message.find("controllers.gantry.axes[1].min"), std::string::npos)
      << rig.error().message;
  EXPECT_NE(rig.error().message.find("finite"), std::string::npos);
}

TEST(RigProfile, MissingFieldIsReported) {
  auto rig = HarvesterWith("max_rate: 5000\\.0, ", "");
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.error().message.find("axes[0].max_rate: missing"), std::string::npos)
      << rig.error().message;
}

TEST(RigProfile, UnknownFieldIsATypo) {
  auto rig = HarvesterWith("status_poll_hz: 10", "status_pol_hz: 10");
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.error().message.find("status_pol_hz: unknown field"), std::string::npos)
      << rig.error().message;
}

TEST(RigProfile, RejectsBadValues) {
  EXPECT_FALSE(HarvesterWith("max: 0\\.0", "max: -2000.0").ok());          // max < min
  EXPECT_FALSE(HarvesterWith("units: mm", "units: deg").ok());             // gantry axes are linear
  EXPECT_FALSE(HarvesterWith("letter: Y", "letter: X").ok());              // repeated axis
  EXPECT_FALSE(HarvesterWith("baud: 115200", "baud: fast").ok());
  EXPECT_FALSE(HarvesterWith("role: gantry", "role: crane").ok());
  EXPECT_FALSE(HarvesterWith("baseline_mm: 48\\.49", "baseline_mm: 60.0").ok());  // vs mountings
  EXPECT_FALSE(HarvesterWith("\\[\\[1, 0, 0\\], \\[0, -1, 0\\]", "[[2, 0, 0], [0, -1, 0]").ok());
  EXPECT_FALSE(HarvesterWith("G4 P\\{claw_s\\}", "G4 P{claw_time}").ok());  // unknown parameter
  EXPECT_FALSE(HarvesterWith("claws_close, claws_open", "claws_close, claws_wave").ok());
  EXPECT_FALSE(HarvesterWith("fx: 640\\.0", "fx: -640.0").ok());            // camera model check
}

TEST(RigProfile, CalibrationFileIsResolvedAgainstTheProfile) {
  auto rig = HarvesterWith("intrinsics: \\{[^}]*\\}", "calibration_file: ../cameras/left.yaml");
  ASSERT_TRUE(rig.ok()) << rig.error().ToString();
  const CameraProfile* left = rig->FindCamera("left");
  ASSERT_NE(left, nullptr);
  EXPECT_FALSE(left->intrinsics.has_value());
  EXPECT_EQ(left->calibration_file, (Resources() / "cameras" / "left.yaml").lexically_normal());
}

TEST(ArmProfile, RejectsANonUrTableForTheAnalyticSolver) {
  std::string text = ReadText(Resources() / "arms" / "ur5e.yaml");
  text = std::regex_replace(text, std::regex("alpha: -90\\.0"), "alpha: -80.0");
  auto arm = ParseArmProfile(text, "arm.yaml");
  ASSERT_FALSE(arm.ok());
  EXPECT_NE(arm.error().message.find("kinematics: dh"), std::string::npos) << arm.error().message;
  text = std::regex_replace(text, std::regex("kinematics: ur"), "kinematics: dh");
  EXPECT_TRUE(ParseArmProfile(text, "arm.yaml").ok());
}

TEST(ArmProfile, ReadyPoseMustBeInsideTheLimits) {
  std::string text = ReadText(Resources() / "arms" / "ur5e.yaml");
  text = std::regex_replace(text, std::regex("\\[0\\.0, -90\\.0, 90\\.0"), "[0.0, 45.0, 90.0");
  auto arm = ParseArmProfile(text, "arm.yaml");
  ASSERT_FALSE(arm.ok());
  EXPECT_NE(arm.error().message.find("ready_joints_deg"), std::string::npos);
}

}  // namespace
}  // namespace anthesis::robot
