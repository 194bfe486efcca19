// `anthesis disparity` and `anthesis bench stereo` as a user runs them.
#include <fstream>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/support/test_data.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;

// A textured pair: right(x) = left(x + 6), plus a 8-bit ground truth at scale 4.
void WritePair(const fs::path& dir, const std::string& left_name, const std::string& right_name,
               const std::string& gt_name) {
  fs::create_directories(dir);
  cv::Mat noise(240, 320, CV_32F);
  cv::RNG rng(12);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.5);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  cv::Mat left;
  noise.convertTo(left, CV_8U);
  cv::Mat right(left.size(), CV_8UC1, cv::Scalar(0));
  left.colRange(6, left.cols).copyTo(right.colRange(0, left.cols - 6));
  cv::imwrite((dir / left_name).string(), left);
  cv::imwrite((dir / right_name).string(), right);
  cv::imwrite((dir / gt_name).string(), cv::Mat(left.size(), CV_8UC1, cv::Scalar(24)));
}

std::string RunAnthesis(const std::string& args, int* code) {
  const auto r = RunCommand(AnthesisBinary().string() + " " + args, true);
  *code = r.exit_code;
  return r.output;
}

TEST(CliDisparity, WritesAPfmThatOpenCvReadsAndJsonTimings) {
  const fs::path dir = MakeTempDir("disparity");
  WritePair(dir, "l.png", "r.png", "gt.pgm");
  int code = 0;
  const std::string out = RunAnthesis("disparity --method sgm " + (dir / "l.png").string() + " " + (dir / "r.png").string() +
                                  " --max-disp 31 --out " + (dir / "d.pfm").string() + " --png " +
                                  (dir / "d.png").string() + " --json",
                              &code);
  ASSERT_EQ(code, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["method"], "sgm");
  EXPECT_EQ(j["width"], 320);
  EXPECT_EQ(j["max_disparity"], 31);
  EXPECT_GT(j["density"].get<double>(), 0.9);
  EXPECT_GT(j["timings_ms"]["total"].get<double>(), 0.0);
  // An independent reader of the file: OpenCV's PFM decoder.
  const cv::Mat d = cv::imread((dir / "d.pfm").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(d.type(), CV_32FC1);
  ASSERT_EQ(d.size(), cv::Size(320, 240));
  int exact = 0;
  int invalid = 0;
  for (int y = 20; y < 220; ++y) {
    for (int x = 40; x < 300; ++x) {
      const float v = d.at<float>(y, x);
      if (!std::isfinite(v)) {
        ++invalid;
      } else if (std::abs(v - 6.0f) < 0.1f) {
        ++exact;
      }
    }
  }
  EXPECT_GT(exact, 200 * 260 * 0.97);
  EXPECT_TRUE(fs::exists(dir / "d.png"));
  fs::remove_all(dir);
}

TEST(CliDisparity, CensusRoiModeMarksTheRestInvalid) {
  const fs::path dir = MakeTempDir("disparity-roi");
  WritePair(dir, "l.png", "r.png", "gt.pgm");
  int code = 0;
  const std::string out = RunAnthesis("disparity --method census " + (dir / "l.png").string() + " " +
                                  (dir / "r.png").string() + " --max-disp 20 --roi 100,50,40,30 --out " +
                                  (dir / "d.pfm").string(),
                              &code);
  ASSERT_EQ(code, 0) << out;
  const cv::Mat d = cv::imread((dir / "d.pfm").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(d.empty());
  EXPECT_FALSE(std::isfinite(d.at<float>(10, 10)));
  EXPECT_NEAR(d.at<float>(60, 110), 6.0f, 0.1f);
  fs::remove_all(dir);
}

TEST(CliDisparity, BadInputsGiveOneLineAndExitTwo) {
  const fs::path dir = MakeTempDir("disparity-bad");
  WritePair(dir, "l.png", "r.png", "gt.pgm");
  cv::imwrite((dir / "small.png").string(), cv::Mat(100, 100, CV_8UC1, cv::Scalar(3)));
  std::ofstream(dir / "junk.png") << "not an image";
  const std::string l = (dir / "l.png").string();
  const std::string out = " --out " + (dir / "d.pfm").string();
  struct Case {
    std::string args;
    std::string message;
  };
  const Case cases[] = {
      {"disparity " + l + " " + (dir / "small.png").string() + " --max-disp 16" + out, "differ in size"},
      {"disparity " + l + " " + (dir / "missing.png").string() + " --max-disp 16" + out, "does not exist"},
      {"disparity " + l + " " + (dir / "junk.png").string() + " --max-disp 16" + out, "cannot decode"},
      {"disparity " + l + " " + l + " --max-disp 400" + out, "not smaller than the image width"},
      {"disparity " + l + " " + l + " --max-disp 16 --method bm" + out, "unknown disparity method"},
      {"disparity " + l + " " + l + " --max-disp 16 --census 8x7" + out, "odd"},
      {"disparity " + l + " " + l + " --max-disp 16 --roi 1,2,3" + out, "ROI"},
  };
  for (const Case& c : cases) {
    int code = 0;
    const std::string text = RunAnthesis(c.args, &code);
    EXPECT_EQ(code, 2) << c.args << "\n" << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.args << "\n" << text;
    EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  }
  fs::remove_all(dir);
}

TEST(CliBenchStereo, ScoresAFolderOfPairsAgainstOpenCv) {
  const fs::path dir = MakeTempDir("bench-stereo");
  // One scene in Middlebury 2003 naming, one named by a manifest.
  WritePair(dir / "alpha", "im2.png", "im6.png", "disp2.pgm");
  WritePair(dir / "beta", "a.png", "b.png", "truth.pgm");
  std::ofstream(dir / "beta" / "pair.json")
      << R"({"left": "a.png", "right": "b.png", "ground_truth": "truth.pgm", "gt_scale": 4, "max_disparity": 15})";
  int code = 0;
  const std::string out = RunAnthesis("bench stereo --data " + dir.string() + " --json " + (dir / "out.json").string() +
                                  " --repeat 1 --no-speed --images " + (dir / "img").string(),
                              &code);
  ASSERT_EQ(code, 0) << out;
  std::ifstream in(dir / "out.json");
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j["scenes"].size(), 2u);
  EXPECT_EQ(j["scenes"][0]["name"], "alpha");
  EXPECT_EQ(j["scenes"][0]["gt_scale"], 4.0);  // estimated from the images
  EXPECT_EQ(j["scenes"][0]["gt_scale_source"], "estimated");
  EXPECT_EQ(j["scenes"][1]["gt_scale_source"], "manifest");
  for (const auto& s : j["scenes"]) {
    bool saw_sgm = false;
    for (const auto& r : s["results"]) {
      if (r["method"] == "sgm") {
        saw_sgm = true;
        EXPECT_LT(r["bad2"].get<double>(), 0.05) << s["name"];
      }
      EXPECT_GE(r["median_ms"].get<double>(), 0.0);
      ASSERT_EQ(r["rounds_ms"].size(), 1u);  // --repeat 1
      EXPECT_EQ(r["rounds_ms"][0].get<double>(), r["median_ms"].get<double>());
    }
    EXPECT_TRUE(saw_sgm);
  }
  EXPECT_FALSE(j["targets"].empty());
  EXPECT_TRUE(fs::exists(dir / "img" / "bad2.png"));
  EXPECT_TRUE(fs::exists(dir / "img" / "alpha_sgm_disparity.png"));
  fs::remove_all(dir);
}

TEST(CliBenchStereo, EmptyFolderIsABadInput) {
  const fs::path dir = MakeTempDir("bench-stereo-empty");
  int code = 0;
  const std::string out = RunAnthesis("bench stereo --data " + dir.string(), &code);
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("no stereo pair found"), std::string::npos) << out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace anthesis::testing
