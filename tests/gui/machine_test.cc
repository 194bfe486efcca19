// The Machine panel off-screen on the simulated rig: connect, alarm, home, jog, dead-man, STOP,
// asserted on state dumps (machine positions and states from the real driver) and pixels.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

double GantryX(const nlohmann::json& dump) { return dump["rig"]["gantry"]["axes"]["X"]["position"].get<double>(); }

// Share of a region's pixels that are strongly red (the STOP button, alarm boxes, error toasts).
double RedShare(const cv::Mat& region) {
  if (region.empty()) return 0.0;
  cv::Mat channels[3];
  cv::split(region, channels);
  cv::Mat g2, b2;
  cv::multiply(channels[1], 2, g2);
  cv::multiply(channels[0], 2, b2);
  const cv::Mat red = (channels[2] > 60) & (channels[2] > g2) & (channels[2] > b2);
  return static_cast<double>(cv::countNonZero(red)) / static_cast<double>(region.total());
}

// The simulated pollinator rig with a 1 s jog heartbeat timeout. The station confirms a held jog
// once per rendered frame, and off-screen (llvmpipe) frames on a loaded 2-core CI machine can
// take longer than the real rig's 150 ms: the client's dead-man would then end the jog, rightly,
// before the release, focus loss or feed hold this test is about. The dead-man's own timing is
// checked against the emulator in GrblIntegration.ContinuousJogStopsWithin50msOfReleaseAndMissedHeartbeat.
std::filesystem::path PollinatorWithSlowFrames() {
  std::ifstream in(SourceDir() / "resources" / "rigs" / "pollinator.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const int timeouts = ReplaceAll(text, "heartbeat_timeout_ms: 150", "heartbeat_timeout_ms: 1000");
  const int arms = ReplaceAll(text, "profile: ../arms/",
                              "profile: " + (SourceDir() / "resources" / "arms").string() + "/");
  EXPECT_EQ(timeouts, 2) << "pollinator.yaml changed: update this test rig";
  EXPECT_EQ(arms, 1) << "pollinator.yaml changed: update this test rig";
  const std::filesystem::path rig = MakeTempDir("gui-machine-rig") / "pollinator_slow_frames.yaml";
  std::ofstream(rig) << text;
  return rig;
}

TEST(GuiMachine, ConnectHomeJogDeadManAndStopOnTheEmulatedGantry) {
  ANTHESIS_REQUIRE_XVFB();
  const std::filesystem::path rig = PollinatorWithSlowFrames();
  const StationRun run =
      RunOffscreen(GuiScript("machine.script"), "machine", "--sim-speed 20 --rig '" + rig.string() + "'");
  ASSERT_EQ(run.exit_code, 0) << run.output;

  // Connected through the emulator's pty; the alarm lock is shown in red with its way out.
  const auto alarm = ReadJson(run.out_dir / "alarm.json");
  EXPECT_TRUE(alarm["rig"]["gantry"]["connected"].get<bool>());
  EXPECT_NE(alarm["rig"]["gantry"]["port"].get<std::string>().find("anthesis-sim-"), std::string::npos);
  EXPECT_NE(alarm["rig"]["gantry"]["version"].get<std::string>().find("1.1"), std::string::npos);
  EXPECT_NE(alarm["rig"]["gantry"]["alarm_remedy"].get<std::string>().find("Home"), std::string::npos);
  const cv::Mat alarm_png = ReadPng(run.out_dir / "alarm.png");
  EXPECT_GT(RedShare(Crop(alarm_png, alarm["ui"]["machine"]["alarm_rect"])), 0.5) << "the alarm box is red";
  EXPECT_GT(RedShare(Crop(alarm_png, alarm["ui"]["menu_stop_rect"])), 0.5) << "the STOP button is red";

  // Motion before homing was refused, visibly.
  const auto homed = ReadJson(run.out_dir / "homed.json");
  bool refused = false;
  for (const auto& a : homed["actions"]) refused = refused || (a["action"] == "jog_step" && !a["ok"].get<bool>());
  for (const auto& n : homed["log"]) {
    refused = refused || n["text"].get<std::string>().find("jog X-10") != std::string::npos;
  }
  EXPECT_TRUE(refused) << "a jog before homing must be refused";
  EXPECT_NEAR(GantryX(homed), -2.0, 0.01) << "GRBL puts a +X homed axis at -pulloff";

  // The step jog moved the machine by exactly 100 mm, and the 3D carriage with it.
  const auto jogged = ReadJson(run.out_dir / "jogged.json");
  EXPECT_NEAR(GantryX(jogged), -102.0, 0.01);
  double carriage_before = 0, carriage_after = 0;
  for (const auto& b : homed["scene"]["moving"]) {
    if (b["role"] == "carriage") carriage_before = b["min"][0].get<double>();
  }
  for (const auto& b : jogged["scene"]["moving"]) {
    if (b["role"] == "carriage") carriage_after = b["min"][0].get<double>();
  }
  EXPECT_NEAR(carriage_after - carriage_before, -100.0, 0.5);
  const cv::Mat view_homed = Crop(ReadPng(run.out_dir / "homed.png"), homed["ui"]["scene"]["viewport_rect"]);
  const cv::Mat view_jogged = Crop(ReadPng(run.out_dir / "jogged.png"), jogged["ui"]["scene"]["viewport_rect"]);
  EXPECT_GT(ChangedPixels(view_homed, view_jogged, 30), 50) << "the 3D view shows the carriage moving";

  // Continuous jog went further and stopped when released: no creep afterwards.
  const auto after_jog = ReadJson(run.out_dir / "after_jog.json");
  const auto still = ReadJson(run.out_dir / "still_after_jog.json");
  EXPECT_LT(GantryX(after_jog), GantryX(jogged) - 5.0);
  EXPECT_DOUBLE_EQ(GantryX(still), GantryX(after_jog)) << "the jog must stop when released";
  EXPECT_FALSE(still["rig"]["gantry"]["jogging"].get<bool>());

  // The Left key jogged -X while held.
  const auto after_key = ReadJson(run.out_dir / "after_key.json");
  EXPECT_LT(GantryX(after_key), GantryX(still) - 2.0);
  EXPECT_EQ(after_key["rig"]["gantry"]["state"], "Idle");

  // Focus loss stopped a +X jog, with a warning.
  const auto focus = ReadJson(run.out_dir / "after_focus_loss.json");
  EXPECT_GT(GantryX(focus), GantryX(after_key));
  bool warned = false;
  for (const auto& n : focus["log"]) warned = warned || n["text"] == "jog stopped: the window lost the focus";
  EXPECT_TRUE(warned);

  // A feed hold ended a held -X jog for good (no increments after it), and said so.
  const auto hold = ReadJson(run.out_dir / "after_hold.json");
  EXPECT_LT(GantryX(hold), GantryX(focus));
  EXPECT_FALSE(hold["rig"]["gantry"]["jogging"].get<bool>());
  EXPECT_EQ(hold["rig"]["gantry"]["state"], "Idle") << "the jog must not start again after the hold";
  bool held_warning = false;
  for (const auto& n : hold["log"]) {
    const std::string text = n["text"].get<std::string>();
    held_warning = held_warning || (text.rfind("gantry jog stopped while held", 0) == 0 &&
                                    text.find("feed hold") != std::string::npos);
  }
  EXPECT_TRUE(held_warning) << hold["log"].dump();

  // STOP held the jog and blocks motion until resumed.
  const auto stopped = ReadJson(run.out_dir / "stopped.json");
  EXPECT_TRUE(stopped["rig"]["stopped"].get<bool>());
  bool blocked = false;
  for (const auto& a : stopped["actions"]) {
    blocked = blocked || (a["action"] == "jog_step" && a["error"].get<std::string>().find("STOP is active") != std::string::npos);
  }
  EXPECT_TRUE(blocked);
}

}  // namespace
}  // namespace anthesis::testing
