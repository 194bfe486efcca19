// The Calibration wizard's stereo step off-screen on the simulated harvester: both cameras of the
// binocular head see one held board (side by side), live corners in both views, auto-captured
// pairs, a solve whose baseline and rotation match the rig profile's true mounting, per-pair
// errors, the rectified live view, a pair removed, saved files that load back.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <Eigen/Geometry>

#include "calibration/camera_file.h"
#include "robot/rig_profile.h"
#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

// Share of pixels in `bgr` that are strongly green and dim in red/blue (the guide lines).
double GreenShare(const cv::Mat& bgr) {
  int green = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      if (p[1] > 150 && p[1] > p[0] + 60 && p[1] > p[2] + 60) ++green;
    }
  }
  return bgr.empty() ? 0.0 : static_cast<double>(green) / (bgr.rows * bgr.cols);
}

TEST(GuiStereoCalibration, CapturePairsSolveBaselineRectifyAndSave) {
  ANTHESIS_REQUIRE_XVFB();
  const std::filesystem::path rig = SourceDir() / "resources" / "rigs" / "harvester.yaml";
  auto profile = robot::LoadRigProfile(rig);
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  auto truth = profile->RightFromLeft();
  ASSERT_TRUE(truth.ok()) << truth.error().message;
  const double true_baseline = truth->translation.norm();

  const std::filesystem::path save_dir = MakeTempDir("gui-stereo-save");
  const StationRun run = RunOffscreenText(GuiScriptWithSaveDir("stereo_calibration.script", save_dir), "stereo_calibration",
                                          "--rig " + rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;

  // Live corners in both halves of the side-by-side view.
  const auto live = ReadJson(run.out_dir / "live_corners.json");
  EXPECT_TRUE(live["calibration"]["stereo"].get<bool>());
  EXPECT_TRUE(live["calibration"]["left_found"].get<bool>());
  EXPECT_TRUE(live["calibration"]["right_found"].get<bool>());
  EXPECT_EQ(live["calibration"]["corners"], 54);
  EXPECT_EQ(live["calibration"]["right_corners"], 54);
  const cv::Mat preview = Crop(ReadPng(run.out_dir / "live_corners.png"), live["ui"]["calibration"]["preview_rect"]);
  ASSERT_GT(preview.cols, 200);
  const int half = preview.cols / 2;
  EXPECT_GT(ColouredShare(preview(cv::Rect(0, 0, half, preview.rows))), 0.01) << "no corners drawn on the left view";
  EXPECT_GT(ColouredShare(preview(cv::Rect(half, 0, preview.cols - half, preview.rows))), 0.01)
      << "no corners drawn on the right view";

  // The solve recovers the rig's true relative pose.
  const auto solved = ReadJson(run.out_dir / "solved.json");
  const auto& cal = solved["calibration"];
  const auto& st = cal["stereo_report"];
  ASSERT_TRUE(st.is_object()) << cal.dump();
  EXPECT_GE(st["pairs_used"].get<int>(), 10);
  EXPECT_NEAR(st["baseline_mm"].get<double>(), true_baseline, 0.5) << "true baseline " << true_baseline;
  const Eigen::Vector3d t(st["translation_mm"][0].get<double>(), st["translation_mm"][1].get<double>(),
                          st["translation_mm"][2].get<double>());
  EXPECT_LT((t - truth->translation).norm(), 1.0) << t.transpose() << " vs " << truth->translation.transpose();
  const double true_rotation_deg = Eigen::AngleAxisd(truth->rotation).angle() * 180.0 / M_PI;
  EXPECT_NEAR(st["rotation_deg"].get<double>(), true_rotation_deg, 0.2);
  EXPECT_GT(st["pose"]["baseline"]["std_dev"].get<double>(), 0.0);
  EXPECT_LT(st["rms_px"].get<double>(), 0.5);
  EXPECT_LT(st["epipolar"]["rms_px"].get<double>(), 0.3);
  EXPECT_GT(st["epipolar"]["points"].get<int>(), 54 * 9);
  for (const char* side : {"left_intrinsics", "right_intrinsics"}) {
    EXPECT_NEAR(st[side]["fx"]["value"].get<double>(), profile->cameras[0].intrinsics->fx, 10.0) << side;
  }
  int with_error = 0;
  for (const auto& v : cal["views"]) with_error += v["left_rms_px"].is_number() && v["right_rms_px"].is_number() ? 1 : 0;
  EXPECT_GE(with_error, 10) << "per-pair errors in both cameras are listed";

  // The rectified live view: on screen, not blank, with its guide lines, rows aligned.
  EXPECT_EQ(cal["rectified"]["width"], 1280);
  ASSERT_TRUE(cal["rectified"]["live_epipolar_rms_px"].is_number()) << cal["rectified"].dump();
  EXPECT_LT(cal["rectified"]["live_epipolar_rms_px"].get<double>(), 0.5);
  const cv::Mat rectified = Crop(ReadPng(run.out_dir / "solved.png"), solved["ui"]["calibration"]["rectified_rect"]);
  ASSERT_GT(rectified.cols * rectified.rows, 120 * 40) << "the rectified view is on screen";
  EXPECT_GT(Contrast(rectified), 20.0) << "the rectified view is flat";
  EXPECT_GT(GreenShare(rectified), 0.002) << "no guide lines on the rectified view";

  // The saved files load back as the solved pair.
  auto opencv = calibration::LoadCalibrationFile(save_dir / "stereo_opencv.yaml");
  ASSERT_TRUE(opencv.ok()) << opencv.error().message;
  ASSERT_TRUE(opencv->right_from_left.has_value());
  ASSERT_TRUE(opencv->right.has_value());
  EXPECT_NEAR(opencv->right_from_left->translation.norm(), st["baseline_mm"].get<double>(), 1e-3);
  auto ros = calibration::LoadCalibrationFiles(save_dir / "stereo_ros_left.yaml", save_dir / "stereo_ros_right.yaml");
  ASSERT_TRUE(ros.ok()) << ros.error().message;
  ASSERT_TRUE(ros->right_from_left.has_value());
  EXPECT_NEAR(ros->right_from_left->translation.norm(), st["baseline_mm"].get<double>(), 0.01);

  const auto summary = ReadJson(run.out_dir / "summary.json");
  EXPECT_TRUE(summary["ok"].get<bool>());
}

}  // namespace
}  // namespace anthesis::testing
