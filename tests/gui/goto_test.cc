// Go to a flower off-screen on the simulated pollinator: with the carriage driven away from the
// flowers, the plan moves the gantry to bring the flower into the arm's reach, then the arm to
// the approach start; the planned path is drawn in the 3D view; nothing moves before the
// confirmation; then both controllers (GRBL emulators on ptys) end where the plan said.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

// Pixels of the path's magenta (0.95, 0.35, 0.95) in a BGR region.
int PathPixels(const cv::Mat& bgr) {
  cv::Mat mask;
  cv::inRange(bgr, cv::Scalar(170, 40, 170), cv::Scalar(255, 130, 255), mask);
  return cv::countNonZero(mask);
}

TEST(GuiGoto, GantryThenArmToTheFlowersApproachAfterConfirmation) {
  ANTHESIS_REQUIRE_XVFB();
  const StationRun run = RunOffscreen(GuiScript("goto.script"), "goto", "--sim-speed 20");
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const auto planned = ReadJson(run.out_dir / "planned.json");
  const auto& plan = planned["goto"];
  ASSERT_TRUE(plan["ok"].get<bool>()) << plan.dump();
  EXPECT_TRUE(plan["gantry_moves"].get<bool>());
  const double x_from = plan["gantry_from"]["X"].get<double>();
  const double x_to = plan["gantry_to"]["X"].get<double>();
  EXPECT_LT(x_from, -1200.0);
  EXPECT_GT(x_to, x_from + 100.0) << "the gantry goes back towards the flowers";
  EXPECT_GE(x_to, -3000.0);
  EXPECT_LE(x_to, 0.0) << "inside the soft limits";
  EXPECT_GE(plan["arm_sweep_clearance_mm"].get<double>(), 25.0);
  // The path: tool now, after the gantry move, the approach start ... standoff.
  ASSERT_GE(plan["path"].size(), 4u);
  EXPECT_EQ(planned["scene"]["approach_path_points"], plan["path"].size());
  EXPECT_NEAR(plan["path"][1][0].get<double>() - plan["path"][0][0].get<double>(), x_to - x_from, 1e-6);
  // Drawn in the 3D view.
  const cv::Mat view = Crop(ReadPng(run.out_dir / "planned.png"), planned["ui"]["scene"]["viewport_rect"]);
  EXPECT_GE(planned["ui"]["scene"]["layers"]["path"].get<int>(), 1);
  EXPECT_GT(PathPixels(view), 30) << "no planned path on screen";

  // Unconfirmed: refused, nothing moved.
  const auto arrived = ReadJson(run.out_dir / "arrived.json");
  std::vector<nlohmann::json> verdicts;
  for (const auto& a : arrived["actions"]) {
    if (a["action"] == "goto_flower") verdicts.push_back(a);
  }
  ASSERT_EQ(verdicts.size(), 2u);
  EXPECT_FALSE(verdicts[0]["ok"].get<bool>());
  EXPECT_NE(verdicts[0]["error"].get<std::string>().find("not confirmed"), std::string::npos);
  EXPECT_TRUE(verdicts[1]["ok"].get<bool>()) << verdicts[1].dump();

  // Confirmed: the gantry at the planned X, the arm at the planned joints.
  EXPECT_EQ(arrived["goto"]["phase"], "done");
  EXPECT_NEAR(arrived["rig"]["gantry"]["axes"]["X"]["position"].get<double>(), x_to, 0.01);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(arrived["rig"]["arm_joints_deg"][i].get<double>(), plan["arm_joints_deg"][i].get<double>(), 0.05) << i;
  }
  // From there the flower is reachable without another gantry move.
  bool reachable = false;
  for (const auto& f : arrived["scene"]["flowers"]) {
    if (f["id"] == arrived["selection"]["flower_id"]) reachable = f["reachable"].get<bool>();
  }
  EXPECT_TRUE(reachable);
}

}  // namespace
}  // namespace anthesis::testing
