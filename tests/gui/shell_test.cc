// The station's shell off-screen: layout, settings, the 3D view, notices, script errors,
// persistence and the frame benchmark, asserted on state dumps and screenshot pixels.
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;

TEST(GuiShell, LayoutSettingsViewPresetsAndToasts) {
  ANTHESIS_REQUIRE_XVFB();
  const StationRun run = RunOffscreen(GuiScript("shell.script"), "shell");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto summary = ReadJson(run.out_dir / "summary.json");
  EXPECT_TRUE(summary["ok"].get<bool>());
  EXPECT_EQ(summary["steps_completed"], summary["steps_total"]);

  // The 3D view is rendered and not blank, and a different preset shows a different picture.
  const auto top = ReadJson(run.out_dir / "scene_top.json");
  const auto orbit = ReadJson(run.out_dir / "scene_orbit.json");
  ASSERT_TRUE(top["ui"]["scene"]["rendered"].get<bool>());
  const cv::Mat top_view = Crop(ReadPng(run.out_dir / "scene_top.png"), top["ui"]["scene"]["viewport_rect"]);
  const cv::Mat orbit_view = Crop(ReadPng(run.out_dir / "scene_orbit.png"), orbit["ui"]["scene"]["viewport_rect"]);
  ASSERT_FALSE(top_view.empty());
  EXPECT_GT(Contrast(top_view), 2.0) << "the 3D view looks blank";
  EXPECT_GT(ChangedPixels(top_view, orbit_view, 40), 300) << "presets and orbit did not move the camera";
  EXPECT_NE(top["ui"]["scene"]["camera"]["position"], orbit["ui"]["scene"]["camera"]["position"]);
  // Top view looks straight down: camera above the focal point on the z axis.
  const auto& pos = top["ui"]["scene"]["camera"]["position"];
  const auto& focal = top["ui"]["scene"]["camera"]["focal_point"];
  EXPECT_NEAR(pos[0].get<double>(), focal[0].get<double>(), 1e-3);
  EXPECT_GT(pos[2].get<double>(), focal[2].get<double>() + 100.0);
  // The rig's soft-limit box (orange) and the camera frustum (yellow) are drawn in their
  // colours (unlit lines, so the colours are exact up to blending at the edges).
  cv::Mat channels[3];
  cv::split(orbit_view, channels);
  const cv::Mat orange = (channels[2] > 200) & (channels[1] > 120) & (channels[1] < 190) & (channels[0] < 80);
  const cv::Mat yellow = (channels[2] > 200) & (channels[1] > 200) & (channels[0] < 120);
  EXPECT_GT(cv::countNonZero(orange), 50);
  EXPECT_GT(cv::countNonZero(yellow), 20);
  EXPECT_EQ(orbit["scene"]["rig"], "pollinator") << "the simulated pollinating rig is the default";

  const auto final_dump = ReadJson(run.out_dir / "final.json");
  EXPECT_EQ(final_dump["panels"]["log"]["area"], "left");
  EXPECT_EQ(final_dump["ui"]["panels"]["log"]["area"], "left");
  EXPECT_FALSE(final_dump["settings"]["camera.show_ids"].get<bool>());
  // The refused value left a visible error toast, drawn in the error colour.
  bool saw_toast = false;
  for (const auto& t : final_dump["toasts"]) {
    if (t["text"].get<std::string>().find("camera.show_ids expects true or false") != std::string::npos) {
      EXPECT_EQ(t["severity"], "error");
      saw_toast = true;
    }
  }
  ASSERT_TRUE(saw_toast) << final_dump["toasts"].dump();
  ASSERT_GE(final_dump["ui"]["toasts"].size(), 1u);
  const cv::Mat toast = Crop(ReadPng(run.out_dir / "final.png"), final_dump["ui"]["toasts"][0]["rect"]);
  ASSERT_FALSE(toast.empty());
  const cv::Scalar colour = cv::mean(toast);
  EXPECT_GT(colour[2], colour[1] + 30.0) << "error toasts are red";
  // The splitters moved: the left column is 40% of the window.
  const double left_width = final_dump["ui"]["areas"]["left"][2].get<double>();
  EXPECT_NEAR(left_width, 0.4 * final_dump["window"]["width"].get<double>(), 2.0);
}

TEST(GuiShell, BadScriptFailsBeforeOpeningAWindowWithFileAndLine) {
  // No display needed: the script is checked first.
  const fs::path dir = MakeTempDir("gui-bad-script");
  {
    std::ofstream out(dir / "bad.script");
    out << "wait_frames 1\nshow_panle log\n";
  }
  const CommandResult result = RunCommand("env -u DISPLAY " + AnthesisBinary().string() +
                                              " --offscreen --script " + (dir / "bad.script").string() +
                                              " --out " + (dir / "out").string(),
                                          true);
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("bad.script:2: unknown command 'show_panle' (did you mean 'show_panel'?)"),
            std::string::npos)
      << result.output;
  const CommandResult missing = RunCommand(AnthesisBinary().string() + " --offscreen --script /no/such.script --out " +
                                               (dir / "out").string(),
                                           true);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("does not exist"), std::string::npos) << missing.output;
  const CommandResult no_out = RunCommand(AnthesisBinary().string() + " --offscreen", true);
  EXPECT_EQ(no_out.exit_code, 2);
  EXPECT_NE(no_out.output.find("--out"), std::string::npos) << no_out.output;
}

TEST(GuiShell, NoDisplayIsAClearErrorNotACrash) {
  const fs::path dir = MakeTempDir("gui-no-display");
  const CommandResult result =
      RunCommand("env -u DISPLAY " + AnthesisBinary().string() + " --offscreen --out " + dir.string(), true);
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("cannot open the station window"), std::string::npos) << result.output;
  // Headless subcommands never need one.
  EXPECT_EQ(RunCommand("env -u DISPLAY " + AnthesisBinary().string() + " version").exit_code, 0);
}

TEST(GuiShell, TimeoutAndRejectedActionsFailTheScriptWithEvidence) {
  ANTHESIS_REQUIRE_XVFB();
  const StationRun wait = RunOffscreenText("wait_frames 1\nwait_until frame.count < 0 timeout=0.5\nquit\n", "timeout");
  EXPECT_EQ(wait.exit_code, 1) << wait.output;
  EXPECT_NE(wait.output.find("timeout.script:2: wait_until frame.count < 0 timeout=0.5: timed out after 0.5 s"),
            std::string::npos)
      << wait.output;
  const auto summary = ReadJson(wait.out_dir / "summary.json");
  EXPECT_FALSE(summary["ok"].get<bool>());
  EXPECT_EQ(summary["steps_completed"], 1);
  EXPECT_TRUE(fs::exists(wait.out_dir / "step_002_failed.png"));
  EXPECT_TRUE(fs::exists(wait.out_dir / "step_002_failed.json"));

  const StationRun rejected = RunOffscreenText("set machine.jog_step_mm -4\n", "rejected");
  EXPECT_EQ(rejected.exit_code, 1) << rejected.output;
  EXPECT_NE(rejected.output.find("action rejected: machine.jog_step_mm must be within"), std::string::npos)
      << rejected.output;
}

TEST(GuiShell, SettingsAndLayoutAreRememberedBetweenSessions) {
  ANTHESIS_REQUIRE_XVFB();
  const fs::path config = MakeTempDir("gui-config");
  const StationRun first = RunOffscreenText(
      "set camera.show_scores true\nmove_panel settings bottom_left\nset_layout left=0.33\nsave_settings\nquit\n",
      "persist-1", "--config-dir " + config.string());
  ASSERT_EQ(first.exit_code, 0) << first.output;
  ASSERT_TRUE(fs::exists(config / "anthesis.ini"));
  const StationRun second = RunOffscreenText(
      "expect settings.camera.show_scores == true\nexpect panels.settings.area == bottom_left\n"
      "expect layout.left_fraction == 0.33\n",
      "persist-2", "--config-dir " + config.string());
  EXPECT_EQ(second.exit_code, 0) << second.output;
  // Without --config-dir an off-screen session starts from the defaults.
  const StationRun fresh = RunOffscreenText("expect settings.camera.show_scores == false\n", "persist-3");
  EXPECT_EQ(fresh.exit_code, 0) << fresh.output;
}

TEST(GuiShell, FrameBenchmarkReportsTimings) {
  ANTHESIS_REQUIRE_XVFB();
  const StationRun run = RunOffscreenText("wait_frames 2\n", "bench", "--frames 20");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto summary = ReadJson(run.out_dir / "summary.json");
  EXPECT_EQ(summary["benchmark"]["frames"], 20);
  EXPECT_GT(summary["benchmark"]["p50_ms"].get<double>(), 0.0);
  EXPECT_GE(summary["benchmark"]["p95_ms"].get<double>(), summary["benchmark"]["p50_ms"].get<double>());
  EXPECT_GT(summary["benchmark"]["scene_p50_ms"].get<double>(), 0.0) << "the 3D view was rendered in each frame";
  EXPECT_NE(summary["gl_renderer"].get<std::string>(), "unknown");
  EXPECT_NE(run.output.find("frame time over 20 frames"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace anthesis::testing
