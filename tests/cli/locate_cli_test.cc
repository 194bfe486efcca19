// `anthesis locate` as a user runs it: view pairs rendered by `anthesis scene render` at known
// poses, the rig profiles of resources/rigs, the 3D pistils checked against the renderer's
// ground truth; bad input gives one line on stderr and exit code 2.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/test_data.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return json::parse(in);
}

CommandResult Anthesis(const std::string& args, bool merge_stderr = true) {
  return RunCommand(AnthesisBinary().string() + " " + args, merge_stderr);
}

std::string Rig(const std::string& name) { return (SourceDir() / "resources" / "rigs" / (name + ".yaml")).string(); }

// Compares every located flower with the true flower whose pistil (stamen centre) is nearest
// to its key point in the image, when that true key point is visible and within max_px (a
// stamen centroid sits a few px off the pistil of a tilted flower), and checks its errors;
// returns how many were compared. With the second view's truth, a located flower must also
// have its pistil visible there (a pistil hidden in the second view has no depth).
int CheckAgainstTruth(const json& located, const json& truth, double max_px, double max_xy_mm, double max_z_mm,
                      const json* second_truth = nullptr) {
  int compared = 0;
  for (const json& f : located["flowers"]) {
    if (f["status"] != "located") {
      EXPECT_FALSE(f["reason"].get<std::string>().empty()) << f.dump();
      EXPECT_TRUE(f["pistil_mm"].is_null()) << f.dump();
      continue;
    }
    const double u = f["pistil_px"][0];
    const double v = f["pistil_px"][1];
    const json* nearest = nullptr;
    double best = std::numeric_limits<double>::infinity();
    for (const json& t : truth["flowers"]) {
      const double d = std::hypot(t["pistil_px"][0].get<double>() - u, t["pistil_px"][1].get<double>() - v);
      if (d < best) {
        best = d;
        nearest = &t;
      }
    }
    EXPECT_GT(f["depth_sigma_mm"].get<double>(), 0.0);
    const json& axis = f["growth_axis"];
    EXPECT_FALSE(axis.is_null()) << f.dump();
    if (!axis.is_null()) {
      EXPECT_NEAR(std::hypot(axis[0].get<double>(), axis[1].get<double>(), axis[2].get<double>()), 1.0, 1e-6);
    }
    if (nearest == nullptr || best > max_px || !(*nearest)["pistil_visible"].get<bool>()) continue;
    if (second_truth != nullptr) {
      for (const json& t2 : (*second_truth)["flowers"]) {
        if (t2["id"] == (*nearest)["id"]) {
          EXPECT_TRUE(t2["pistil_visible"].get<bool>())
              << "located a flower whose pistil the second view does not see: " << f.dump();
        }
      }
    }
    const json& p = (*nearest)["pistil_in_camera_mm"];
    EXPECT_NEAR(f["pistil_mm"][0].get<double>(), p[0].get<double>(), max_xy_mm) << f.dump();
    EXPECT_NEAR(f["pistil_mm"][1].get<double>(), p[1].get<double>(), max_xy_mm) << f.dump();
    EXPECT_NEAR(f["pistil_mm"][2].get<double>(), p[2].get<double>(), max_z_mm) << f.dump();
    ++compared;
  }
  return compared;
}

TEST(CliLocate, TwoViewsOfTheMovedCameraGivePistilsWithinPaperCsCriterion) {
  const fs::path dir = MakeTempDir("locate_cli_two_view");
  // The camera moves 30 mm along the carriage travel (world +X = image x), as the pollinator
  // profile's two_view_baseline_mm says.
  auto render = Anthesis("scene render --species cantaloupe --seed 11 --stereo gantry --gantry-offset 30,0,0 --out " +
                         dir.string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  const std::string first = (dir / "scene_000011_first.png").string();
  const std::string second = (dir / "scene_000011_second.png").string();
  const std::string overlay = (dir / "overlay.png").string();
  auto run = Anthesis("locate --rig " + Rig("pollinator") + " --left " + first + " --right " + second + " --overlay " +
                          overlay + " --json",
                      false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const json j = json::parse(run.output);
  EXPECT_EQ(j["rig"], "pollinator");
  EXPECT_EQ(j["mode"], "two-view");
  EXPECT_EQ(j["species"], "cantaloupe");
  EXPECT_NEAR(j["motion_mm"][0].get<double>(), 30.0, 1e-9);
  EXPECT_NEAR(j["rectification"]["baseline_mm"].get<double>(), 30.0, 1e-9);
  EXPECT_GT(j["timings_ms"]["total"].get<double>(), 0.0);
  ASSERT_FALSE(j["flowers"].empty());
  // Paper C's success criterion: |dx|, |dy| < 3 mm and |dz| < 10 mm.
  // Scene 11 has a flower whose pistil a leaf hides in the second view: it must come out as
  // no_depth (pistil hidden in the second view), not at the leaf's depth.
  const json second_truth = ReadJson(dir / "scene_000011_second.json");
  EXPECT_GE(CheckAgainstTruth(j, ReadJson(dir / "scene_000011_first.json"), 5.0, 3.0, 10.0, &second_truth), 2);
  bool hidden_reported = false;
  for (const json& f : j["flowers"]) {
    hidden_reported = hidden_reported || f["reason"].get<std::string>().find("hidden in the second view") != std::string::npos;
  }
  EXPECT_TRUE(hidden_reported) << j.dump();
  EXPECT_TRUE(fs::exists(overlay));

  // The same move given explicitly, and the human-readable summary.
  auto text = Anthesis("locate --rig pollinator --motion-mm 30,0,0 --left " + first + " --right " + second);
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_NE(text.output.find("flowers located"), std::string::npos) << text.output;
  EXPECT_NE(text.output.find("pistil ("), std::string::npos) << text.output;
  fs::remove_all(dir);
}

TEST(CliLocate, BinocularHeadTriangulatesStamensWithinFiveMillimetres) {
  const fs::path dir = MakeTempDir("locate_cli_binocular");
  // The harvester's nominal cameras: f = 640 px, no distortion, baseline 48.49 mm.
  auto render = Anthesis(
      "scene render --species chrysanthemum --seed 11 --stereo binocular --baseline 48.49 "
      "--intrinsics 640,640,319.5,239.5 --distortion 0,0,0,0,0 --out " +
      dir.string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  auto run = Anthesis("locate --rig " + Rig("harvester") + " --left " + (dir / "scene_000011_left.png").string() +
                          " --right " + (dir / "scene_000011_right.png").string() + " --json",
                      false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const json j = json::parse(run.output);
  EXPECT_EQ(j["mode"], "binocular");
  EXPECT_EQ(j["species"], "chrysanthemum");
  EXPECT_TRUE(j["motion_mm"].is_null());
  EXPECT_NEAR(j["rectification"]["baseline_mm"].get<double>(), 48.49, 0.01);
  EXPECT_GT(j["right_detections"].get<int>(), 0);
  for (const json& f : j["flowers"]) {
    if (f["status"] == "located") {
      EXPECT_GE(f["right_id"].get<int>(), 0) << f.dump();
    }
  }
  EXPECT_GE(CheckAgainstTruth(j, ReadJson(dir / "scene_000011_left.json"), 10.0, 3.0, 5.0), 3);
  fs::remove_all(dir);
}

TEST(CliLocate, BadInputGivesOneLineAndExitCodeTwo) {
  const fs::path dir = MakeTempDir("locate_cli_bad");
  auto render = Anthesis("scene render --species cantaloupe --seed 5 --stereo gantry --out " + dir.string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  auto small = Anthesis("scene render --species cantaloupe --seed 5 --width 320 --height 240 --out " +
                        (dir / "small").string());
  ASSERT_EQ(small.exit_code, 0) << small.output;
  const std::string l = (dir / "scene_000005_first.png").string();
  const std::string r = (dir / "scene_000005_second.png").string();
  const std::string s = (dir / "small" / "scene_000005.png").string();
  {
    std::ofstream(dir / "corrupt.png") << "not a png";
    std::ofstream(dir / "bad.yaml") << "name: x\ncameras: [\n";
  }
  const std::string corrupt = (dir / "corrupt.png").string();
  const std::string bad_rig = (dir / "bad.yaml").string();
  const struct {
    std::string args;
    std::string message;
  } cases[] = {
      {"--left " + l + " --right " + (dir / "missing.png").string(), "does not exist"},
      {"--left " + corrupt + " --right " + r, "cannot decode"},
      {"--left " + l + " --right " + s, "640x480 / 320x240"},          // different sizes
      {"--left " + s + " --right " + s, "cameras are 640x480"},        // not the rig's size
      {"--left " + l + " --right " + r + " --motion-mm 0,0,0", "zero baseline"},
      {"--left " + l + " --right " + r + " --motion-mm nan,0,0", "not dx,dy,dz"},
      {"--left " + l + " --right " + r + " --motion-mm 30,0", "not dx,dy,dz"},
      {"--left " + l + " --right " + r + " --motion-mm 0,0,30", "sideways move"},
      {"--rig harvester --left " + l + " --right " + r + " --motion-mm 30,0,0", "one-camera rigs"},
      {"--rig " + bad_rig + " --left " + l + " --right " + r, "malformed YAML"},
      {"--rig " + (dir / "none.yaml").string() + " --left " + l + " --right " + r, "no such file"},
      {"--left " + l + " --right " + r + " --species rose", "unknown species"},
      {"--left " + l + " --right " + r + " --min-depth 500 --max-depth 100", "depth range"},
  };
  for (const auto& c : cases) {
    const auto result = Anthesis("locate " + c.args + " 2>&1");
    EXPECT_EQ(result.exit_code, 2) << c.args << "\n" << result.output;
    EXPECT_NE(result.output.find("anthesis locate: error:"), std::string::npos) << result.output;
    EXPECT_NE(result.output.find(c.message), std::string::npos) << c.args << "\n" << result.output;
    EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace anthesis::testing
