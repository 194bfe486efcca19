// `anthesis calibrate`, `calib show`, `calib convert` as a user runs them, on rendered
// chessboard images (and the real stereo views when ../shared/data is present).
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calibration/synthetic_views.h"
#include "tests/support/test_data.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;
namespace cal = anthesis::calibration;
using nlohmann::json;

const cal::ChessboardSpec kBoard{9, 6, 25.0};

class CalibrationCli : public ::testing::Test {
 protected:
  // Twelve rendered views of a known camera and their right-camera twins 48.5 mm away,
  // rendered once into a shared folder (each test runs in its own process under ctest).
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / "anthesis-calibration-cli-views-v1");
    if (fs::exists(*dir_ / "complete")) return;
    const fs::path staging = MakeTempDir("calibration_cli_views");
    cal::SyntheticViewOptions options;
    options.view_count = 12;
    options.corner_noise_px = 0.0;
    options.margin_px = 30;
    options.max_fill = 0.6;
    options.seed = 8;
    const cal::CameraModel camera = cal::CameraModel::PaperC();
    auto views = cal::MakeSyntheticViews(camera, kBoard, options);
    ASSERT_TRUE(views.ok());
    const Rigid3 right_from_left(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-48.5, 0, 0));
    cal::BoardRenderOptions render;
    render.blur_sigma_px = 0.7;
    render.noise_sigma = 1.5;
    for (size_t i = 0; i < views->size(); ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "view%02zu.png", i);
      auto image = cal::RenderBoardImage(camera, kBoard, (*views)[i].camera_from_board, render);
      ASSERT_TRUE(image.ok());
      cv::imwrite((staging / name).string(), *image);
      std::snprintf(name, sizeof name, "right%02zu.png", i);
      auto right = cal::RenderBoardImage(camera, kBoard, right_from_left * (*views)[i].camera_from_board, render);
      ASSERT_TRUE(right.ok());
      cv::imwrite((staging / name).string(), *right);
    }
    std::ofstream(staging / "complete") << "rendered views\n";
    std::error_code ec;
    fs::rename(staging, *dir_, ec);  // another process may have won the race: use its copy
    if (ec) fs::remove_all(staging);
  }
  static void TearDownTestSuite() { delete dir_; }

  // A scratch folder for one test's outputs.
  static fs::path Out(const std::string& name) { return MakeTempDir("calibration_cli_" + name); }

  static std::string Views(const std::string& prefix = "view") {
    std::string list;
    for (int i = 0; i < 12; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%s%02d.png", prefix.c_str(), i);
      list.append(" ").append((*dir_ / name).string());  // not " " + string&&: GCC 12 -Wrestrict bug
    }
    return list;
  }
  static CommandResult Anthesis(const std::string& args) { return RunCommand(AnthesisBinary().string() + " " + args, true); }
  static json ReadJson(const fs::path& path) {
    std::ifstream in(path);
    return json::parse(in);
  }

  static fs::path* dir_;
};

fs::path* CalibrationCli::dir_ = nullptr;

TEST_F(CalibrationCli, CalibratesRenderedViewsAndWritesFileJsonAndPicture) {
  const fs::path out = Out("mono");
  const auto result = Anthesis("calibrate --board 9x6 --square-mm 25" + Views() + " --out " + (out / "cam.yaml").string() +
                               " --json " + (out / "report.json").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("held-out"), std::string::npos) << result.output;
  const json j = ReadJson(out / "report.json");
  EXPECT_EQ(j["command"], "calibrate");
  EXPECT_EQ(j["model"], "pinhole5");
  EXPECT_LT(j["rms_px"].get<double>(), 0.2);
  EXPECT_LT(j["heldout_rms_px"].get<double>(), 0.3);
  const double fx = j["intrinsics"]["fx"]["value"];
  EXPECT_NEAR(fx, cal::CameraModel::PaperC().fx, 0.01 * fx);
  EXPECT_GT(j["intrinsics"]["cx"]["std_dev"].get<double>(), 0.0);
  ASSERT_EQ(j["per_view"].size(), 12u);
  EXPECT_GE(j["per_view"][0]["rms_px"].get<double>(), j["per_view"][11]["rms_px"].get<double>());  // worst first
  EXPECT_EQ(j["per_view"][0]["detector"], "sector_based");
  EXPECT_TRUE(j["camera"]["uncertainty"]["grid_px"].is_array());
  EXPECT_TRUE(j["camera"]["opencv_same_corners"]["rms_px"].is_number());
  EXPECT_TRUE(j["rejected_views"].empty());
  EXPECT_FALSE(cv::imread((out / "report.png").string()).empty());

  // The camera file reads back, and converts to ROS and back without loss.
  const auto show = Anthesis("calib show " + (out / "cam.yaml").string() + " --json");
  ASSERT_EQ(show.exit_code, 0) << show.output;
  const json shown = json::parse(show.output);
  EXPECT_NEAR(shown["camera"]["fx"].get<double>(), fx, 1e-9);
  EXPECT_TRUE(shown["camera_std_dev"]["fx"].is_number());
  const auto to_ros = Anthesis("calib convert " + (out / "cam.yaml").string() + " " + (out / "ost.yaml").string() + " --to ros");
  ASSERT_EQ(to_ros.exit_code, 0) << to_ros.output;
  const auto ros = Anthesis("calib show " + (out / "ost.yaml").string() + " --json");
  ASSERT_EQ(ros.exit_code, 0) << ros.output;
  EXPECT_EQ(json::parse(ros.output)["format"], "ros");
  EXPECT_NEAR(json::parse(ros.output)["camera"]["fx"].get<double>(), fx, 1e-9);
  const auto text = Anthesis("calib show " + (out / "ost.yaml").string());
  EXPECT_NE(text.output.find("fx"), std::string::npos);
}

TEST_F(CalibrationCli, StereoReportsThePoseAndTheEpipolarError) {
  const fs::path out = Out("stereo");
  const auto result = Anthesis("calibrate --board 9x6 --square-mm 25" + Views() + " --right" + Views("right") + " --out " +
                               (out / "rig.yaml").string() + " --json " + (out / "rig.json").string() + " --folds 3");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const json j = ReadJson(out / "rig.json");
  EXPECT_TRUE(j["stereo"].is_object());
  const double baseline = j["stereo"]["right_from_left"]["baseline_mm"]["value"];
  EXPECT_NEAR(baseline, 48.5, 0.5);
  EXPECT_GT(j["stereo"]["right_from_left"]["tx_mm"]["std_dev"].get<double>(), 0.0);
  EXPECT_LT(j["stereo"]["epipolar_error_px"]["median"].get<double>(), 0.2);
  EXPECT_TRUE(j["right_intrinsics"]["fx"]["std_dev"].is_number());
  const auto show = Anthesis("calib show " + (out / "rig.yaml").string() + " --json");
  ASSERT_EQ(show.exit_code, 0) << show.output;
  EXPECT_NEAR(json::parse(show.output)["right_from_left"]["baseline_mm"].get<double>(), baseline, 1e-6);
}

TEST_F(CalibrationCli, ListsImagesWithoutABoardAsRejected) {
  const fs::path out = Out("blank");
  const fs::path blank = out / "blank.png";
  cv::imwrite(blank.string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(120)));
  const auto result = Anthesis("calibrate --board 9x6 --square-mm 25" + Views() + " " + blank.string() + " --out " +
                               (out / "cam.yaml").string() + " --json " + (out / "r.json").string() + " --no-png --folds 0");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const json j = ReadJson(out / "r.json");
  ASSERT_EQ(j["rejected_views"].size(), 1u);
  EXPECT_EQ(j["rejected_views"][0]["stage"], "detection");
  EXPECT_NE(j["rejected_views"][0]["name"].get<std::string>().find("blank.png"), std::string::npos);
  EXPECT_TRUE(j["heldout_rms_px"].is_null());
  EXPECT_FALSE(fs::exists(out / "r.png"));
}

TEST_F(CalibrationCli, BadInputFailsWithOneLineAndExitTwo) {
  const fs::path scratch = Out("bad_input");
  const fs::path corrupt = scratch / "corrupt.png";
  std::ofstream(corrupt) << "this is not a png";
  const fs::path bad_yaml = scratch / "bad.yaml";
  std::ofstream(bad_yaml) << "camera_matrix: [1, 2\n  :: {{";
  const fs::path nan_yaml = scratch / "nan.yaml";
  std::ofstream(nan_yaml) << "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
                             "  data: [.nan, 0, 320, 0, 800, 240, 0, 0, 1]\ndistortion_model: plumb_bob\n"
                             "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n";
  const std::string out = " --out " + (scratch / "x.yaml").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"calibrate --board 9x6 --square-mm 25" + Views() + " " + corrupt.string() + out, "corrupt.png"},
      {"calibrate --board 9x6 --square-mm 25" + Views() + " /no/such/image.png" + out, "does not exist"},
      {"calibrate --board 9by6 --square-mm 25" + Views() + out, "COLSxROWS"},
      {"calibrate --board 9x6 --square-mm -1" + Views() + out, "square size"},
      {"calibrate --board 9x6 --square-mm 25 --model kannala" + Views() + out, "unknown lens model"},
      {"calibrate --board 9x6 --square-mm 25" + Views() + " --right " + (*dir_ / "right00.png").string() + out, "pairs"},
      {"calib show " + bad_yaml.string(), "not valid YAML"},
      {"calib show " + nan_yaml.string(), "NaN"},
      {"calib show /no/such/file.yaml", "does not exist"},
      {"calib convert " + nan_yaml.string() + " " + (scratch / "y.yaml").string() + " --to opencv", "NaN"},
      {"calib convert " + bad_yaml.string() + " " + (scratch / "y.yaml").string() + " --to matlab", "unknown calibration file format"},
  };
  for (const auto& [args, message] : cases) {
    const auto result = Anthesis(args);
    EXPECT_EQ(result.exit_code, 2) << args << "\n" << result.output;
    EXPECT_NE(result.output.find(message), std::string::npos) << args << "\n" << result.output;
    // One line on stderr, no crash trace.
    EXPECT_LE(std::count(result.output.begin(), result.output.end(), '\n'), 1) << args << "\n" << result.output;
  }
}

TEST_F(CalibrationCli, TooFewBoardsIsAFailedJob) {
  const fs::path scratch = Out("few");
  const fs::path blank = scratch / "blank.png";
  cv::imwrite(blank.string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(120)));
  std::string images;
  for (int i = 0; i < 3; ++i) images.append(" ").append(blank.string());
  const auto result = Anthesis("calibrate --board 9x6 --square-mm 25" + images + " --out " + (scratch / "z.yaml").string());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("at least 3"), std::string::npos) << result.output;
}

TEST(CalibrationCliReal, RealStereoViews) {
  ANTHESIS_REQUIRE_DATA(data, "chessboard-stereo");
  const fs::path out = MakeTempDir("calibration_cli_real");
  std::string left;
  std::string right;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    left.append(" ").append((data / name).string());
    std::snprintf(name, sizeof name, "right%02d.jpg", i);
    right.append(" ").append((data / name).string());
  }
  const auto result = RunCommand(AnthesisBinary().string() + " calibrate --board 9x6 --square-mm 1" + left + " --right" + right +
                                     " --out " + (out / "rig.yaml").string() + " --json " + (out / "rig.json").string(),
                                 true);
  ASSERT_EQ(result.exit_code, 0) << result.output;
  std::ifstream in(out / "rig.json");
  const json j = json::parse(in);
  EXPECT_LT(j["left"]["rms_px"].get<double>(), 0.15);
  EXPECT_LE(j["left"]["rms_all_px"].get<double>(), j["left"]["opencv_same_corners"]["rms_px"].get<double>() + 1e-9);
  EXPECT_LE(j["stereo"]["epipolar_error_px"]["median"].get<double>(), 0.2);
  fs::remove_all(out);
}

}  // namespace
}  // namespace anthesis::testing
