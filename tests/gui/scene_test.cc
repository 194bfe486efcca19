// The 3D scene off-screen with markers: a two-view pair taken by moving the simulated rig's
// camera with the emulated gantry, its depth view, the located flowers as markers where the
// dump says they project, their reachability colour and the selected flower's approach path.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

cv::Mat ChangedPixels(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  return cv::max(cv::max(channels[0], channels[1]), channels[2]) > 20;
}

cv::Rect RectOf(const nlohmann::json& r) {
  return cv::Rect(static_cast<int>(r[0].get<double>()), static_cast<int>(r[1].get<double>()),
                  static_cast<int>(r[2].get<double>()), static_cast<int>(r[3].get<double>()));
}

TEST(GuiScene, PairDepthAndFlowerMarkersInThe3DView) {
  ANTHESIS_REQUIRE_XVFB();
  const StationRun run = RunOffscreen(GuiScript("scene.script"), "scene");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto on = ReadJson(run.out_dir / "markers_on.json");
  const auto off = ReadJson(run.out_dir / "markers_off.json");

  // The pair: the profile's 30 mm gantry baseline, flowers located at working depths with
  // sub-centimetre uncertainty.
  const auto& pair = on["pair"];
  EXPECT_EQ(pair["phase"], "done");
  EXPECT_FALSE(pair["binocular"].get<bool>());
  EXPECT_NEAR(pair["baseline_mm"].get<double>(), 30.0, 0.5);
  EXPECT_GT(pair["density"].get<double>(), 0.4);
  EXPECT_GT(pair["cloud_points"].get<int>(), 5000);
  int located = 0;
  for (const auto& f : pair["flowers"]) {
    if (!f["located"].get<bool>()) continue;
    ++located;
    EXPECT_GT(f["depth_mm"].get<double>(), 150.0) << f.dump();
    EXPECT_LT(f["depth_mm"].get<double>(), 1000.0) << f.dump();
    for (const auto& s : f["sigma_mm"]) EXPECT_LT(s.get<double>(), 15.0) << f.dump();
    const auto& a = f["growth_axis"];
    const double norm = std::hypot(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
    EXPECT_NEAR(norm, 1.0, 1e-6);
  }
  EXPECT_GE(located, 2);
  EXPECT_EQ(on["scene"]["flowers"].size(), static_cast<size_t>(located));
  // Every marker says why it is (not) reachable.
  for (const auto& f : on["scene"]["flowers"]) EXPECT_FALSE(f["reach_note"].get<std::string>().empty()) << f.dump();

  // Reachability was planned on the reach worker, not on the UI thread: the verdict was applied
  // on a later UI frame than the one that asked for it (the frame loop went on meanwhile), and
  // no marker is still "checking" once it has answered.
  const auto checked = ReadJson(run.out_dir / "reach_checked.json");
  const auto& reach = checked["scene"]["reach"];
  EXPECT_GE(reach["applied"].get<int>(), 1) << reach.dump();
  EXPECT_EQ(reach["checking"].get<int>(), 0) << reach.dump();
  EXPECT_GT(reach["applied_frame"].get<int>(), reach["submitted_frame"].get<int>()) << reach.dump();
  EXPECT_GT(reach["last_check_ms"].get<double>(), 0.0) << reach.dump();
  for (const auto& f : on["scene"]["flowers"]) {
    EXPECT_FALSE(f["checking"].get<bool>()) << f.dump();
    EXPECT_NE(f["reach_note"], "checking") << f.dump();
  }

  const cv::Mat png_on = ReadPng(run.out_dir / "markers_on.png");
  const cv::Mat png_off = ReadPng(run.out_dir / "markers_off.png");

  // The depth view beside the camera image is a colour disparity map, not a blank square.
  const cv::Mat depth = Crop(png_on, on["ui"]["camera"]["depth_rect"]);
  ASSERT_GT(depth.cols * depth.rows, 80 * 60);
  EXPECT_GT(3.0 * Contrast(depth), 60.0);  // summed per-channel std dev
  EXPECT_GT(LitPixels(depth, 30), depth.cols * depth.rows / 3) << "the depth view is mostly black";

  // The markers are drawn where the dump says the flowers project, in the reachable colour.
  const auto& scene_ui = on["ui"]["scene"];
  EXPECT_TRUE(scene_ui["rendered"].get<bool>());
  EXPECT_EQ(scene_ui["layers"]["flowers"].get<int>(), 3 * located) << "a disc, an arrow and an ellipsoid each";
  const cv::Rect viewport = RectOf(scene_ui["viewport_rect"]);
  const cv::Mat changed = ChangedPixels(png_on, png_off);
  int changed_total = 0;
  for (const auto& marker : scene_ui["markers"]) {
    const cv::Point p(static_cast<int>(marker["screen"][0].get<double>()),
                      static_cast<int>(marker["screen"][1].get<double>()));
    if (!viewport.contains(p)) continue;
    const cv::Rect around = cv::Rect(p.x - 12, p.y - 12, 25, 25) & viewport;
    const int n = cv::countNonZero(changed(around));
    EXPECT_GT(n, 10) << "nothing drawn at flower " << marker["flower_id"];
    changed_total += n;
    // Reachable markers are green, unreachable ones red (the approach planner's verdict).
    const cv::Mat region = png_on(around);
    int green = 0, red = 0;
    for (int y = 0; y < region.rows; ++y) {
      for (int x = 0; x < region.cols; ++x) {
        if (!changed(around).at<uchar>(y, x)) continue;
        const cv::Vec3b c = region.at<cv::Vec3b>(y, x);
        green += c[1] > c[2] + 10 && c[1] > c[0] + 10;
        red += c[2] > c[1] + 10 && c[2] > c[0] + 10;
      }
    }
    if (marker["reachable"].get<bool>()) {
      EXPECT_GT(green, n / 4) << "flower " << marker["flower_id"];
    } else {
      EXPECT_GT(red, n / 4) << "flower " << marker["flower_id"];
    }
  }
  EXPECT_GT(changed_total, 0);
  // The selected flower has its approach path drawn.
  const auto selected = ReadJson(run.out_dir / "selected.json");
  // The first located flower (ids follow the detector, so the script picks by place, not by id).
  const int selected_id = selected["selection"]["flower_id"].get<int>();
  EXPECT_GE(selected_id, 1);
  EXPECT_GE(selected["scene"]["approach_path_points"].get<int>(), 2);
  EXPECT_GE(selected["ui"]["scene"]["layers"]["path"].get<int>(), 1);
  bool flagged = false;
  for (const auto& f : selected["scene"]["flowers"]) flagged = flagged || (f["id"] == selected_id && f["selected"] == true);
  EXPECT_TRUE(flagged);

  // The move to the second located flower's approach start: refused unconfirmed; confirmed, the arm ends where
  // the planner's joint move said when the flower is reachable, else the planner's reason is shown.
  const auto after = ReadJson(run.out_dir / "after_goto.json");
  int reachable = 0;
  nlohmann::json moved;  // the second located flower, selected for the move
  const int move_id = after["selection"]["flower_id"].get<int>();
  EXPECT_NE(move_id, selected_id);
  for (const auto& f : after["scene"]["flowers"]) {
    reachable += f["reachable"].get<bool>() ? 1 : 0;
    if (f["id"] == move_id) moved = f;
  }
  EXPECT_GE(reachable, 1) << "no flower of this scene is reachable";
  std::vector<nlohmann::json> goto_verdicts;
  for (const auto& a : after["actions"]) {
    if (a["action"] == "goto_flower") goto_verdicts.push_back(a);
  }
  ASSERT_EQ(goto_verdicts.size(), 2u);
  EXPECT_FALSE(goto_verdicts[0]["ok"].get<bool>());
  EXPECT_NE(goto_verdicts[0]["error"].get<std::string>().find("not confirmed"), std::string::npos);
  ASSERT_FALSE(moved.is_null());
  // Planned with a gantry move when needed (tests/gui/goto_test.cc covers that case).
  if (after["goto"]["ok"].get<bool>()) {
    EXPECT_TRUE(goto_verdicts[1]["ok"].get<bool>()) << goto_verdicts[1].dump();
    EXPECT_EQ(after["goto"]["phase"], "done") << after["goto"].dump();
    const std::string line = after["goto"]["arm_line"].get<std::string>();
    // "G1X263.199Y-119.535Z151.895A...": each axis ends where the line sent it.
    for (const char axis : std::string("XYZABC")) {
      const size_t at = line.find(axis, 2);
      ASSERT_NE(at, std::string::npos) << line;
      const double wanted = std::stod(line.substr(at + 1));
      const double reached = after["rig"]["arm"]["axes"][std::string(1, axis)]["position"].get<double>();
      EXPECT_NEAR(reached, wanted, 0.01) << axis << " in " << line;
    }
  } else {
    EXPECT_FALSE(goto_verdicts[1]["ok"].get<bool>());
    EXPECT_EQ(goto_verdicts[1]["error"], after["goto"]["reason"]);
    EXPECT_FALSE(moved["reachable"].get<bool>());
  }

  const auto summary = ReadJson(run.out_dir / "summary.json");
  EXPECT_TRUE(summary["ok"].get<bool>());
}

}  // namespace
}  // namespace anthesis::testing
