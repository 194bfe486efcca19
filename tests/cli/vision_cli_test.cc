// End-to-end tests of `anthesis segment` and `anthesis detect` as a user runs them.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/test_data.h"
#include "tests/vision/synthetic_flowers.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;
using vision::testing::DrawScene;
using vision::testing::SyntheticFlower;

std::vector<SyntheticFlower> TwoFlowers() {
  SyntheticFlower a;
  a.centre = {100, 90};
  a.semi_major = 45;
  a.semi_minor = 32;
  a.angle_deg = 90;  // like a flower tilted along A -> B: the minor axis lies along the arrow
  a.pistil_offset = {-8, 0};
  a.pistil_radius = 5;
  SyntheticFlower b;
  b.centre = {250, 170};
  b.semi_major = 35;
  b.semi_minor = 30;
  b.pistil_offset = {0, 6};
  return {a, b};
}

class VisionCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("vision-cli");
    cv::Mat truth;
    yellow_ = (dir_ / "yellow.png").string();
    white_ = (dir_ / "white.jpg").string();
    cv::imwrite(yellow_, DrawScene({320, 240}, TwoFlowers(), false, &truth));
    cv::imwrite(white_, DrawScene({320, 240}, TwoFlowers(), true));
    truth_ = truth;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Bin() const { return AnthesisBinary().string(); }

  fs::path dir_;
  std::string yellow_;
  std::string white_;
  cv::Mat truth_;
};

TEST_F(VisionCli, SegmentWritesAnEightBitMaskOfTheImageSize) {
  for (std::string method : {"best", "twolevel", "otsu"}) {
    const std::string mask = (dir_ / ("mask-" + method + ".png")).string();
    const auto r = RunCommand(Bin() + " segment --method " + method + " " + yellow_ + " --mask-out " + mask, true);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const cv::Mat m = cv::imread(mask, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(m.type(), CV_8UC1) << method;
    ASSERT_EQ(m.size(), cv::Size(320, 240));
    EXPECT_EQ(cv::countNonZero((m != 0) & (m != 255)), 0) << "only 0 and 255";
    const double overlap = cv::countNonZero(m & truth_) / static_cast<double>(cv::countNonZero(m | truth_));
    if (method != "otsu") {
      EXPECT_GT(overlap, 0.9) << method;
    }
  }
}

TEST_F(VisionCli, SegmentJsonReportsTheMethodAndItsThresholds) {
  const std::string mask = (dir_ / "m.png").string();
  const auto r = RunCommand(Bin() + " segment --species cantaloupe --method twolevel " + yellow_ + " --mask-out " + mask + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["method"], "twolevel");
  EXPECT_EQ(j["grey"], "yellowness");
  EXPECT_EQ(j["width"], 320);
  EXPECT_LT(j["two_level"]["mu1"].get<double>(), j["two_level"]["mu2"].get<double>());
  EXPECT_GT(j["flower_fraction"].get<double>(), 0.05);
  EXPECT_TRUE(j["timings_ms"].contains("total"));
  const auto fcm = RunCommand(Bin() + " segment --species chrysanthemum --method fcm " + white_ + " --mask-out " + mask + " --json");
  ASSERT_EQ(fcm.exit_code, 0) << fcm.output;
  EXPECT_EQ(nlohmann::json::parse(fcm.output)["fcm"]["centres"].size(), 3u);
}

TEST_F(VisionCli, DetectJsonListsEachFlowerWithItsKeyPoints) {
  const std::string overlay = (dir_ / "overlay.png").string();
  const auto r = RunCommand(Bin() + " detect --species cantaloupe " + yellow_ + " --overlay-out " + overlay + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  ASSERT_EQ(j["flowers"].size(), 2u);
  const auto& f = j["flowers"][0];
  EXPECT_EQ(f["id"], 1);
  EXPECT_EQ(f["bbox"].size(), 4u);
  EXPECT_NEAR(f["pistil"][0].get<double>(), 92.0, 1.0);
  EXPECT_NEAR(f["pistil"][1].get<double>(), 90.0, 1.0);
  EXPECT_NEAR(f["ellipse"]["centre"][0].get<double>(), 100.0, 1.0);
  EXPECT_NEAR(f["ellipse"]["axes"][0].get<double>(), 45.0, 2.0);
  const double orientation = f["orientation_deg"].get<double>();  // A -> B points right: 0 deg
  EXPECT_LT(std::min(orientation, 360.0 - orientation), 4.0) << orientation;
  EXPECT_GT(f["tilt_deg"].get<double>(), 30.0);
  EXPECT_NEAR(std::remainder(f["paper"]["orientation_deg"].get<double>(), 360.0), 0.0, 4.0);
  ASSERT_TRUE(f["growth"].is_object());
  EXPECT_NEAR(std::remainder(f["growth"]["axis_deg"].get<double>(), 180.0), 0.0, 3.0);
  EXPECT_TRUE(f["growth"]["axis_in_camera"].is_null());  // no --camera
  EXPECT_GT(f["score"].get<double>(), 0.5);
  EXPECT_GT(f["contour"].size(), 50u);
  EXPECT_FALSE(f.contains("stamen_centroid"));
  for (const char* stage : {"segment.grey", "regions", "keypoints", "total"}) {
    EXPECT_TRUE(j["timings_ms"].contains(stage)) << stage;
  }
  const cv::Mat o = cv::imread(overlay);
  EXPECT_EQ(o.size(), cv::Size(320, 240));
  const auto c = RunCommand(Bin() + " detect --species chrysanthemum " + white_ + " --json --no-contours");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  const auto jc = nlohmann::json::parse(c.output);
  ASSERT_EQ(jc["flowers"].size(), 2u);
  EXPECT_TRUE(jc["flowers"][0].contains("stamen_centroid"));
  EXPECT_FALSE(jc["flowers"][0].contains("contour"));
}

TEST_F(VisionCli, DetectWithACameraFileReportsTheGrowthAxisInTheCameraFrame) {
  const std::string camera = (dir_ / "camera.yaml").string();
  {
    std::ofstream out(camera);
    out << "%YAML:1.0\n---\nimage_width: 320\nimage_height: 240\n"
           "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 400., 0., 160., 0., 400., 120., 0., 0., 1. ]\n"
           "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
           "   data: [ 0., 0., 0., 0., 0. ]\n";
  }
  const auto r = RunCommand(Bin() + " detect --species cantaloupe " + yellow_ + " --camera " + camera + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  ASSERT_EQ(j["flowers"].size(), 2u);
  const auto& g = j["flowers"][0]["growth"];
  EXPECT_TRUE(g["perspective"].get<bool>());
  ASSERT_EQ(g["axis_in_camera"].size(), 3u);
  const double x = g["axis_in_camera"][0], y = g["axis_in_camera"][1], z = g["axis_in_camera"][2];
  EXPECT_NEAR(x * x + y * y + z * z, 1.0, 1e-6);
  EXPECT_GT(x, 0.3);  // leans right (orientation ~0 deg) ...
  EXPECT_LT(z, -0.5);  // ... and faces the camera
  // A camera of another image size is a bad input.
  {
    std::ofstream out(camera);
    out << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
           "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 400., 0., 320., 0., 400., 240., 0., 0., 1. ]\n"
           "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
           "   data: [ 0., 0., 0., 0., 0. ]\n";
  }
  const auto bad = RunCommand(Bin() + " detect --species cantaloupe " + yellow_ + " --camera " + camera + " 2>&1");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("camera model is 640x480"), std::string::npos) << bad.output;
  const auto missing = RunCommand(Bin() + " detect --species cantaloupe " + yellow_ + " --camera " + camera + ".none");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
}

TEST_F(VisionCli, DetectPrintsATableWithoutJson) {
  const auto r = RunCommand(Bin() + " detect --species cantaloupe " + yellow_);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 flower(s)"), std::string::npos) << r.output;
}

TEST_F(VisionCli, BadImagesGiveOneLineErrorsAndExitTwo) {
  const std::string mask = (dir_ / "m.png").string();
  std::ofstream(dir_ / "empty.png").close();
  std::ofstream(dir_ / "text.png") << "not an image\n";
  cv::imwrite((dir_ / "black.png").string(), cv::Mat(64, 64, CV_8UC3, cv::Scalar(0, 0, 0)));
  cv::imwrite((dir_ / "tiny.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(0, 90, 200)));
  const std::vector<std::string> inputs = {
      (dir_ / "missing.png").string(), (dir_ / "empty.png").string(), (dir_ / "text.png").string(),
      dir_.string(), (dir_ / "black.png").string(), (dir_ / "tiny.png").string()};
  for (const auto& input : inputs) {
    for (const std::string& cmd : {Bin() + " segment " + input + " --mask-out " + mask,
                                   Bin() + " detect --species chrysanthemum " + input}) {
      const auto r = RunCommand(cmd, true);
      EXPECT_EQ(r.exit_code, 2) << cmd << "\n" << r.output;
      EXPECT_NE(r.output.find("error:"), std::string::npos) << r.output;
      EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    }
  }
  EXPECT_FALSE(fs::exists(mask));
}

TEST_F(VisionCli, BadArgumentsExitTwo) {
  const std::string mask = (dir_ / "m.png").string();
  EXPECT_EQ(RunCommand(Bin() + " segment " + yellow_, true).exit_code, 2);  // no --mask-out
  EXPECT_EQ(RunCommand(Bin() + " segment --species rose " + yellow_ + " --mask-out " + mask, true).exit_code, 2);
  EXPECT_EQ(RunCommand(Bin() + " segment --method kmeans " + yellow_ + " --mask-out " + mask, true).exit_code, 2);
  EXPECT_EQ(RunCommand(Bin() + " detect " + yellow_, true).exit_code, 2);  // no --species
}

}  // namespace
}  // namespace anthesis::testing

namespace anthesis::testing {
namespace {

// The floors on real photographs: best F1 >= 0.85 on the yellow and on the white
// flowers, and at least 0.05 above Otsu on grey.
TEST(BenchSegmentReal, BestMeetsTheFloorsOnTheRealPhotos) {
  ANTHESIS_REQUIRE_DATA(data, "flowers-real");
  const auto dir = MakeTempDir("segment-real");
  const auto out = dir / "real.json";
  const auto r = RunCommand(AnthesisBinary().string() + " bench segment-real --data " + data.string() +
                                " --json " + out.string(),
                            true);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(out);
  const auto j = nlohmann::json::parse(in);
  const auto& t = j["targets"];
  EXPECT_GE(t["yellow_best_f1"].get<double>(), 0.85);
  EXPECT_GE(t["white_best_f1"].get<double>(), 0.85);
  EXPECT_GE(t["best_minus_otsu"].get<double>(), 0.05);
  EXPECT_TRUE(t["passed"].get<bool>());
  // Both halves hold up on their own (the parameters are not fitted to one of them).
  for (const char* half : {"A", "B"}) {
    EXPECT_GE(j["halves"][half]["yellow"]["methods"]["best"]["f1"].get<double>(), 0.85) << half;
    EXPECT_GE(j["halves"][half]["white"]["methods"]["best"]["f1"].get<double>(), 0.85) << half;
  }
  EXPECT_GE(j["per_image"].size(), 40u);
  // Each group names the species its photos ran as.
  EXPECT_EQ(j["groups"]["yellow"]["species"], "cantaloupe");
  EXPECT_EQ(j["groups"]["white"]["species"], "chrysanthemum");
  if (j["groups"].contains("other-as-chrysanthemum")) {
    EXPECT_EQ(j["groups"]["other-as-chrysanthemum"]["species"], "chrysanthemum");
  }
  std::filesystem::remove_all(dir);
}

TEST(BenchSegmentReal, AMissingDataFolderIsABadInput) {
  const auto r = RunCommand(AnthesisBinary().string() + " bench segment-real --data /nonexistent/flowers", true);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace anthesis::testing

namespace anthesis::testing {
namespace {

TEST(Demo, RendersDetectsAndWritesTheOverlay) {
  const auto dir = MakeTempDir("demo");
  const auto r = RunCommand(AnthesisBinary().string() + " demo --out " + (dir / "out").string(), true);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("detected"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("timings (ms"), std::string::npos) << r.output;
  const cv::Mat overlay = cv::imread((dir / "out/overlay.png").string());
  EXPECT_EQ(overlay.size(), cv::Size(640, 480));
  EXPECT_EQ(RunCommand(AnthesisBinary().string() + " demo --species rose", true).exit_code, 2);
  std::filesystem::remove_all(dir);
}

TEST(BenchVision, WritesTheJsonReportAndPlots) {
  const auto dir = MakeTempDir("bench-vision");
  const auto json_path = dir / "v.json";
  const auto r = RunCommand(AnthesisBinary().string() + " bench vision --species chrysanthemum --scenes 2 --seed 3 --json " +
                                json_path.string(),
                            true);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(json_path);
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["scenes"], 2);
  for (const char* m : {"best", "twolevel", "otsu", "fcm", "fcm-pixel"}) {
    ASSERT_TRUE(j["segmentation"].contains(m)) << m;
    EXPECT_GT(j["segmentation"][m]["f1"].get<double>(), 0.0) << m;
  }
  // Fast and pixel-wise FCM give the same masks.
  EXPECT_DOUBLE_EQ(j["segmentation"]["fcm"]["f1"].get<double>(), j["segmentation"]["fcm-pixel"]["f1"].get<double>());
  EXPECT_GT(j["detection"]["targets"].get<int>(), 5);
  EXPECT_GT(j["detection"]["recall"].get<double>(), 0.5);
  EXPECT_TRUE(j["timings_ms"].contains("total"));
  EXPECT_EQ(j["per_scene"].size(), 2u);
  for (const auto& name : j["plots"]) {
    EXPECT_FALSE(cv::imread((dir / name.get<std::string>()).string()).empty()) << name;
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "v.md"));
  EXPECT_EQ(RunCommand(AnthesisBinary().string() + " bench vision --scenes 0 --json " + json_path.string(), true).exit_code, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace anthesis::testing
