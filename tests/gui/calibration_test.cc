// The Calibration wizard off-screen: the simulated rig camera sees a printed board held in one
// pose after another; live corners on screen, auto-capture, coverage, a solve whose camera
// matches the rig profile's true intrinsics, per-view errors, removal of a view, saved files
// that load back.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "calibration/camera_file.h"
#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

TEST(GuiCalibration, CaptureViewsSolveRemoveAndSave) {
  ANTHESIS_REQUIRE_XVFB();
  const std::filesystem::path save_dir = MakeTempDir("gui-calib-save");
  const StationRun run = RunOffscreenText(GuiScriptWithSaveDir("calibration.script", save_dir), "calibration");
  ASSERT_EQ(run.exit_code, 0) << run.output;

  // Live corners: the board found with all 54 corners, drawn in colour over the grey board.
  const auto live = ReadJson(run.out_dir / "live_corners.json");
  EXPECT_TRUE(live["calibration"]["board_found"].get<bool>());
  EXPECT_EQ(live["calibration"]["corners"], 54);
  const cv::Mat live_png = ReadPng(run.out_dir / "live_corners.png");
  const cv::Mat preview = Crop(live_png, live["ui"]["calibration"]["preview_rect"]);
  ASSERT_GT(preview.cols * preview.rows, 100 * 70);
  EXPECT_GT(ColouredShare(preview), 0.01) << "no corner markers drawn on the live view";

  // Captured views fill the coverage bars and the heat map.
  const auto captured = ReadJson(run.out_dir / "captured.json");
  const auto& cal = captured["calibration"];
  ASSERT_GE(cal["views"].size(), 10u);
  ASSERT_EQ(cal["coverage"]["bars"].size(), 4u);
  for (const auto& bar : cal["coverage"]["bars"]) EXPECT_GT(bar["progress"].get<double>(), 0.1) << bar.dump();
  EXPECT_GT(cal["coverage"]["covered_fraction"].get<double>(), 0.2);
  const cv::Mat heat = Crop(ReadPng(run.out_dir / "captured.png"), captured["ui"]["calibration"]["heat_rect"]);
  ASSERT_FALSE(heat.empty());
  cv::Mat mean, stddev;
  cv::meanStdDev(heat, mean, stddev);
  EXPECT_GT(stddev.at<double>(0) + stddev.at<double>(1) + stddev.at<double>(2), 30.0) << "the heat map is flat";

  // The solve recovers the rig profile's camera (fx 833.42, fy 833.73, cx 316.25, cy 241.62).
  const auto solved = ReadJson(run.out_dir / "solved.json");
  const auto& report = solved["calibration"]["report"];
  ASSERT_TRUE(report.is_object()) << solved["calibration"].dump();
  EXPECT_LT(report["rms_px"].get<double>(), 0.5);
  EXPECT_NEAR(report["intrinsics"]["fx"]["value"].get<double>(), 833.42, 15.0);
  EXPECT_NEAR(report["intrinsics"]["fy"]["value"].get<double>(), 833.73, 15.0);
  EXPECT_NEAR(report["intrinsics"]["cx"]["value"].get<double>(), 316.25, 15.0);
  EXPECT_NEAR(report["intrinsics"]["cy"]["value"].get<double>(), 241.62, 15.0);
  EXPECT_GT(report["intrinsics"]["fx"]["std_dev"].get<double>(), 0.0);
  EXPECT_LT(report["heldout_rms_px"].get<double>(), 1.0);
  EXPECT_GT(report["uncertainty"]["mean_px"].get<double>(), 0.0);
  int with_error = 0;
  for (const auto& v : solved["calibration"]["views"]) with_error += v["rms_px"].is_number() ? 1 : 0;
  EXPECT_GE(with_error, 8) << "per-view errors are listed";
  const cv::Mat uncertainty = Crop(ReadPng(run.out_dir / "solved.png"), solved["ui"]["calibration"]["uncertainty_rect"]);
  EXPECT_GT(uncertainty.cols * uncertainty.rows, 60 * 40) << "the uncertainty map is on screen";
  {
    // Inside the Calibration panel's area, not scrolled out of it.
    const auto& r = solved["ui"]["calibration"]["uncertainty_rect"];
    const auto& area = solved["ui"]["areas"][solved["panels"]["calibration"]["area"].get<std::string>()];
    EXPECT_LE(r[1].get<double>() + r[3].get<double>(), area[1].get<double>() + area[3].get<double>() + 1.0) << r << area;
    EXPECT_LE(r[0].get<double>() + r[2].get<double>(), area[0].get<double>() + area[2].get<double>() + 1.0) << r << area;
    cv::Mat m, sd;
    cv::meanStdDev(uncertainty, m, sd);
    EXPECT_GT(sd.at<double>(0) + sd.at<double>(1) + sd.at<double>(2), 20.0) << "the uncertainty map is flat";
  }

  // The saved files load back as the solved camera.
  auto opencv = calibration::LoadCalibrationFile(save_dir / "camera_opencv.yaml");
  ASSERT_TRUE(opencv.ok()) << opencv.error().message;
  ASSERT_TRUE(opencv->camera.has_value());
  EXPECT_NEAR(opencv->camera->fx, report["intrinsics"]["fx"]["value"].get<double>(), 1e-3);
  auto ros = calibration::LoadCalibrationFile(save_dir / "camera_ros.yaml");
  ASSERT_TRUE(ros.ok()) << ros.error().message;
  EXPECT_EQ(ros->format, calibration::CalibrationFileFormat::kRos);

  const auto summary = ReadJson(run.out_dir / "summary.json");
  EXPECT_TRUE(summary["ok"].get<bool>());
}

}  // namespace
}  // namespace anthesis::testing
