// `anthesis scene render` end to end: the files a user gets, readable by OpenCV and any JSON
// reader, consistent with each other; bad arguments give one line and exit code 2.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/test_data.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return nlohmann::json::parse(in);
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

CommandResult Scene(const std::string& args) {
  return RunCommand(AnthesisBinary().string() + " scene render " + args + " 2>&1", false);
}

TEST(CliSceneRender, WritesImagesMasksDepthAndTruthThatAgree) {
  const fs::path dir = MakeTempDir("scene_cli_flowers");
  const auto result = Scene("--species chrysanthemum --seed 9 --count 2 --depth png16 --parts --out " +
                            dir.string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const nlohmann::json index = ReadJson(dir / "scenes.json");
  ASSERT_EQ(index["views"].size(), 2u);
  EXPECT_EQ(index["views"][0]["seed"], 9);
  EXPECT_EQ(index["views"][1]["seed"], 10);
  int pistils_checked = 0;
  for (const auto& entry : index["views"]) {
    const auto& files = entry["view"];
    const cv::Mat image = cv::imread((dir / files["image"].get<std::string>()).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat mask = cv::imread((dir / files["instance_mask"].get<std::string>()).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat parts = cv::imread((dir / files["part_mask"].get<std::string>()).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat depth = cv::imread((dir / files["depth"].get<std::string>()).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(image.type(), CV_8UC3);
    ASSERT_EQ(mask.type(), CV_16UC1);
    ASSERT_EQ(parts.type(), CV_8UC1);
    ASSERT_EQ(depth.type(), CV_16UC1);
    EXPECT_EQ(image.size(), cv::Size(640, 480));
    const nlohmann::json truth = ReadJson(dir / files["truth"].get<std::string>());
    EXPECT_EQ(truth["species"], "chrysanthemum");
    EXPECT_EQ(truth["camera"]["fx"], 833.42);
    ASSERT_FALSE(truth["flowers"].empty());
    for (const auto& f : truth["flowers"]) {
      const int visible = cv::countNonZero(mask == f["id"].get<int>());
      EXPECT_EQ(visible, f["visible_pixels"].get<int>());
      if (!f["pistil_visible"].get<bool>()) continue;
      const int u = static_cast<int>(std::lround(f["pistil_px"][0].get<double>()));
      const int v = static_cast<int>(std::lround(f["pistil_px"][1].get<double>()));
      EXPECT_EQ(mask.at<uint16_t>(v, u), f["id"].get<int>());
      EXPECT_EQ(parts.at<uint8_t>(v, u), 3);  // stamen
      // Depth in 0.1 mm: the disc apex, within a millimetre.
      EXPECT_NEAR(depth.at<uint16_t>(v, u) / 10.0, f["pistil_in_camera_mm"][2].get<double>(), 1.0);
      ++pistils_checked;
    }
  }
  EXPECT_GT(pistils_checked, 3);
}

TEST(CliSceneRender, SameArgumentsGiveTheSameBytes) {
  const fs::path a = MakeTempDir("scene_cli_same_a"), b = MakeTempDir("scene_cli_same_b");
  ASSERT_EQ(Scene("--seed 4 --out " + a.string()).exit_code, 0);
  ASSERT_EQ(Scene("--seed 4 --threads 1 --out " + b.string()).exit_code, 0);
  EXPECT_EQ(ReadBytes(a / "scene_000004.png"), ReadBytes(b / "scene_000004.png"));
  EXPECT_EQ(ReadBytes(a / "scene_000004_mask.png"), ReadBytes(b / "scene_000004_mask.png"));
  EXPECT_FALSE(ReadBytes(a / "scene_000004.png").empty());
}

TEST(CliSceneRender, BinocularPairsAndGantryPairs) {
  const fs::path dir = MakeTempDir("scene_cli_stereo");
  ASSERT_EQ(Scene("--species chrysanthemum --stereo binocular --out " + dir.string()).exit_code, 0);
  const nlohmann::json index = ReadJson(dir / "scenes.json");
  EXPECT_DOUBLE_EQ(index["baseline_mm"].get<double>(), 48.49);
  const nlohmann::json left = ReadJson(dir / "scene_000001_left.json");
  const nlohmann::json right = ReadJson(dir / "scene_000001_right.json");
  ASSERT_EQ(left["flowers"].size(), right["flowers"].size());
  // The right camera sits 48.49 mm to the right: every point is 48.49 mm further left in it.
  const auto& l = left["flowers"][0]["pistil_in_camera_mm"];
  const auto& r = right["flowers"][0]["pistil_in_camera_mm"];
  EXPECT_NEAR(l[0].get<double>() - r[0].get<double>(), 48.49, 1e-6);
  EXPECT_NEAR(l[2].get<double>(), r[2].get<double>(), 1e-6);
  EXPECT_TRUE(fs::exists(dir / "scene_000001_right.png"));

  const fs::path gantry = MakeTempDir("scene_cli_gantry");
  ASSERT_EQ(Scene("--stereo gantry --gantry-offset 25,0,5 --out " + gantry.string()).exit_code, 0);
  const nlohmann::json g = ReadJson(gantry / "scenes.json");
  EXPECT_EQ(g["gantry_offset_mm"][0], 25.0);
  EXPECT_TRUE(fs::exists(gantry / "scene_000001_second.png"));
}

TEST(CliSceneRender, ChessboardViewsCarryTheirCorners) {
  const fs::path dir = MakeTempDir("scene_cli_board");
  ASSERT_EQ(Scene("--chessboard 7x5 --square 30 --count 2 --out " + dir.string()).exit_code, 0);
  const nlohmann::json truth = ReadJson(dir / "board_000002.json");
  EXPECT_EQ(truth["chessboard"]["inner_cols"], 7);
  EXPECT_EQ(truth["chessboard"]["corners_px"].size(), 35u);
  EXPECT_TRUE(truth["chessboard"]["all_corners_in_image"].get<bool>());
  const cv::Mat image = cv::imread((dir / "board_000002.png").string());
  EXPECT_FALSE(image.empty());
}

TEST(CliSceneRender, BadArgumentsGiveOneLineAndExitCode2) {
  const fs::path dir = MakeTempDir("scene_cli_bad");
  for (const std::string args :
       {"--species rose", "--count 0", "--flowers many", "--chessboard 9by6", "--depth-range 300",
        "--stereo triple", "--camera-eye 0,0,0", "--width 4", "--distortion 0.1,x", "--light noon",
        "--seed -1", "--depth exr"}) {
    const auto result = Scene(args + " --out " + dir.string());
    EXPECT_EQ(result.exit_code, 2) << args << ": " << result.output;
    EXPECT_NE(result.output.find("error"), std::string::npos) << args;
    EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << args << ": " << result.output;
  }
  EXPECT_EQ(Scene("--species cantaloupe").exit_code, 2);  // --out is required
  EXPECT_FALSE(fs::exists(dir / "scenes.json"));
}

}  // namespace
}  // namespace anthesis::testing
