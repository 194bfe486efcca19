// `anthesis calibrate`, `calib show`, `calib convert` as a user runs them, on rendered
// chessboard images (and the real stereo views when ../shared/data is present).
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calibration/camera_file.h"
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

TEST_F(CalibrationCli, CtrlCCancelsAndWritesNothing) {
  const fs::path out = Out("cancel");
  const fs::path file = out / "rig.yaml";
  // A stereo job (24 images, several seconds) interrupted as Ctrl-C would, once it has installed
  // its SIGINT handler (bit 2 of SigCgt) and half a second more. A fixed delay raced the start-up
  // under load: a background job of `sh` starts with SIGINT ignored, so an early signal was lost.
  const std::string job = AnthesisBinary().string() + " calibrate --board 9x6 --square-mm 25" + Views() + " --right" +
                          Views("right") + " --out " + file.string() + " --json " + (out / "rig.json").string();
  const std::string wait_for_handler =
      R"(i=0; while [ $i -lt 600 ]; do c=$(sed -n "s/^SigCgt:[[:space:]]*//p" /proc/$pid/status 2>/dev/null); )"
      R"(d=${c#"${c%?}"}; [ -n "$d" ] && [ $(( 0x$d & 2 )) -ne 0 ] && break; i=$((i+1)); sleep 0.05; done; sleep 0.5; )";
  const auto result =
      RunCommand("sh -c '" + job + " & pid=$!; " + wait_for_handler + "kill -INT $pid; wait $pid; echo exit=$?'", true);
  EXPECT_NE(result.output.find("exit=130"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("cancelled"), std::string::npos) << "stopped by the command, not by the signal: " << result.output;
  EXPECT_FALSE(fs::exists(file));
  EXPECT_FALSE(fs::exists(out / "rig.json"));
}

Eigen::Matrix3d RotationDeg(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz * M_PI / 180, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry * M_PI / 180, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx * M_PI / 180, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Writes the camera file and returns its path.
fs::path WriteCamera(const fs::path& dir, const cal::CameraModel& camera) {
  cal::CalibrationFile file;
  file.camera = camera;
  const fs::path path = dir / "cam.yaml";
  EXPECT_TRUE(cal::SaveOpenCvFile(path, file).ok());
  return path;
}

// Renders the board seen from camera_from_board into dir/name.
void RenderView(const fs::path& dir, const std::string& name, const cal::CameraModel& camera, const cal::ChessboardSpec& board,
                const Rigid3& camera_from_board, uint64_t seed) {
  cal::BoardRenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 1.5;
  render.seed = seed;
  auto image = cal::RenderBoardImage(camera, board, camera_from_board, render);
  ASSERT_TRUE(image.ok()) << image.error().message;
  ASSERT_TRUE(cv::imwrite((dir / name).string(), *image));
}

// A camera on the carriage looking down at a board on the bed; the Y axis travels 1.5 % more
// than commanded (wrong steps/mm). Rendered images, a views file, the command as a user runs it.
TEST(CalibrationRigCli, GantryFindsTheRotationAndTheStepsPerMmError) {
  const fs::path out = MakeTempDir("calibration_cli_gantry");
  const cal::CameraModel camera = cal::CameraModel::PaperC();
  const cal::ChessboardSpec board{9, 6, 15.0};
  const Eigen::Matrix3d camera_from_gantry = RotationDeg(178.0, 1.5, 88.0);
  const Eigen::Matrix3d gantry_from_board = RotationDeg(0, 0, 3.0);
  const Eigen::Vector3d scale(1.0, 1.015, 1.0);
  const Eigen::Vector3d camera_at_zero(120.0, 80.0, 400.0);
  const Eigen::Vector3d board_origin(60.0, 40.0, 0.0);
  std::ofstream views(out / "views.yaml");
  views << "views:\n";
  int index = 0;
  for (double x : {-30.0, 0.0, 30.0}) {
    for (double y : {-20.0, 0.0, 20.0}) {
      const Eigen::Vector3d p(x, y, 0.0);
      const Eigen::Vector3d centre = camera_at_zero + scale.cwiseProduct(p);
      const Rigid3 camera_from_board(camera_from_gantry * gantry_from_board, camera_from_gantry * (board_origin - centre));
      const std::string name = "pos" + std::to_string(index) + ".png";
      RenderView(out, name, camera, board, camera_from_board, 50 + index++);
      views << "  - image: " << name << "\n    position_mm: [" << x << ", " << y << ", 0]\n";
    }
  }
  views.close();
  const fs::path cam = WriteCamera(out, camera);
  const auto result = RunCommand(AnthesisBinary().string() + " calib gantry --board 9x6 --square-mm 15 --camera " + cam.string() + " " +
                                     (out / "views.yaml").string() + " --board-origin-mm 60,40,0 --json " + (out / "g.json").string(),
                                 true);
  ASSERT_EQ(result.exit_code, 0) << result.output;
  std::ifstream in(out / "g.json");
  const json j = json::parse(in);
  EXPECT_EQ(j["views"], 9);
  const auto& q = j["camera_from_gantry"]["quaternion_wxyz"];
  const Eigen::Quaterniond found(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
  EXPECT_LT(found.angularDistance(Eigen::Quaterniond(camera_from_gantry)) * 180 / M_PI, 0.2);
  EXPECT_NEAR(j["axis_scale"][1].get<double>(), 1.015, 3e-3);
  EXPECT_NEAR(j["axis_scale"][0].get<double>(), 1.0, 3e-3);
  EXPECT_TRUE(j["axis_scale"][2].is_null());  // Z did not move
  EXPECT_LT(j["rms_px"].get<double>(), 0.3);
  ASSERT_TRUE(j["camera_in_gantry_at_zero_mm"].is_array());
  EXPECT_NEAR(j["camera_in_gantry_at_zero_mm"][2].get<double>(), 400.0, 3.0);
  EXPECT_NE(result.output.find("multiply steps/mm"), std::string::npos) << result.output;

  // A views file with a NaN position is refused with one line.
  std::ofstream(out / "nan.yaml") << "views:\n  - image: pos0.png\n    position_mm: [.nan, 0, 0]\n";
  const auto bad = RunCommand(AnthesisBinary().string() + " calib gantry --board 9x6 --square-mm 15 --camera " + cam.string() + " " +
                                  (out / "nan.yaml").string(),
                              true);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("NaN"), std::string::npos) << bad.output;
  fs::remove_all(out);
}

// A camera on an arm's gripper looking at a board on the table, twelve arm poses.
TEST(CalibrationRigCli, HandEyeRecoversTheCameraMount) {
  const fs::path out = MakeTempDir("calibration_cli_handeye");
  const cal::CameraModel camera = cal::CameraModel::PaperC();
  const cal::ChessboardSpec board{9, 6, 15.0};
  const Rigid3 gripper_from_camera(RotationDeg(-5, 3, 91), Eigen::Vector3d(30.0, -12.0, 55.0));
  const Rigid3 base_from_board(RotationDeg(180, 0, 10), Eigen::Vector3d(420.0, 30.0, 0.0));
  std::ofstream views(out / "views.yaml");
  views << "views:\n";
  const Eigen::Vector3d target = base_from_board * Eigen::Vector3d(60.0, 37.5, 0.0);  // the board centre
  for (int i = 0; i < 12; ++i) {
    // The camera 480 mm from the board, 20-30 degrees off its normal from twelve directions and
    // rolled differently each time: the arm rotates about every axis between views.
    const double a = i * M_PI / 6;
    const double tilt = (20.0 + 5.0 * (i % 3)) * M_PI / 180;
    const Eigen::Vector3d eye = target + 480.0 * Eigen::Vector3d(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), std::cos(tilt));
    const double roll = a + 1.3 * i;
    const Rigid3 camera_from_base = LookAt(eye, target, Eigen::Vector3d(std::cos(roll), std::sin(roll), 0.0));
    const Rigid3 base_from_gripper = camera_from_base.Inverse() * gripper_from_camera.Inverse();
    const Rigid3 camera_from_board = camera_from_base * base_from_board;
    const std::string name = "arm" + std::to_string(i) + ".png";
    RenderView(out, name, camera, board, camera_from_board, 80 + i);
    const Eigen::AngleAxisd aa(base_from_gripper.rotation);
    const Eigen::Vector3d rv = aa.axis() * aa.angle() * 180 / M_PI;
    const Eigen::Vector3d& t = base_from_gripper.translation;
    char line[256];
    std::snprintf(line, sizeof line,
                  "  - image: %s\n    base_from_gripper:\n      translation_mm: [%.6f, %.6f, %.6f]\n"
                  "      rotation_vector_deg: [%.8f, %.8f, %.8f]\n",
                  name.c_str(), t.x(), t.y(), t.z(), rv.x(), rv.y(), rv.z());
    views << line;
  }
  views.close();
  const fs::path cam = WriteCamera(out, camera);
  const auto result = RunCommand(AnthesisBinary().string() + " calib handeye --board 9x6 --square-mm 15 --camera " + cam.string() + " " +
                                     (out / "views.yaml").string() + " --json " + (out / "h.json").string(),
                                 true);
  ASSERT_EQ(result.exit_code, 0) << result.output;
  std::ifstream in(out / "h.json");
  const json j = json::parse(in);
  EXPECT_EQ(j["setup"], "eye_in_hand");
  EXPECT_GE(j["views"].get<int>(), 10) << j["rejected_views"].dump();
  const auto& t = j["gripper_from_camera"]["translation_mm"];
  EXPECT_LT((Eigen::Vector3d(t[0], t[1], t[2]) - gripper_from_camera.translation).norm(), 2.0) << result.output;
  const auto& q = j["gripper_from_camera"]["quaternion_wxyz"];
  const Eigen::Quaterniond found(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
  EXPECT_LT(found.angularDistance(gripper_from_camera.rotation) * 180 / M_PI, 0.2) << result.output;
  EXPECT_LE(j["rms_px"].get<double>(), j["opencv_rms_px"].get<double>() + 1e-9);
  EXPECT_TRUE(j["camera_mount_parameters"]["tx_mm"]["std_dev"].is_number()) << j["camera_mount_parameters"].dump();
  fs::remove_all(out);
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
