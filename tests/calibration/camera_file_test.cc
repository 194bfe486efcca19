#include "calibration/camera_file.h"

#include <fstream>

#include <gtest/gtest.h>

#include "tests/support/test_data.h"

namespace anthesis::calibration {
namespace {

namespace fs = std::filesystem;

class CameraFileTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = anthesis::testing::MakeTempDir("camera_file"); }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  fs::path dir_;
};

CameraModel Camera(LensModel lens) {
  CameraModel c = CameraModel::PaperC();
  c.lens = lens;
  if (lens == LensModel::kPinhole8) c.distortion = {0.1, -0.2, 0.001, -0.002, 0.05, 0.02, -0.01, 0.005};
  if (lens == LensModel::kFisheye) c.distortion = {0.05, -0.02, 0.004, -0.001};
  return c;
}

void ExpectSameCamera(const CameraModel& a, const CameraModel& b, double tol = 1e-12) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.lens, b.lens);
  EXPECT_NEAR(a.fx, b.fx, tol * a.fx);
  EXPECT_NEAR(a.fy, b.fy, tol * a.fy);
  EXPECT_NEAR(a.cx, b.cx, tol * a.cx);
  EXPECT_NEAR(a.cy, b.cy, tol * a.cy);
  ASSERT_EQ(a.distortion.size(), b.distortion.size());
  for (size_t i = 0; i < a.distortion.size(); ++i) EXPECT_NEAR(a.distortion[i], b.distortion[i], 1e-14);
}

CalibrationFile Stereo(LensModel lens) {
  CalibrationFile file;
  file.camera = Camera(lens);
  CameraModel right = Camera(lens);
  right.fx += 3.5;
  right.cx -= 4.25;
  file.right = right;
  file.right_from_left = Rigid3(Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, 0.1).normalized()).toRotationMatrix(),
                                Eigen::Vector3d(-48.5, 0.7, -1.2));
  return file;
}

class CameraFileLensTest : public CameraFileTest, public ::testing::WithParamInterface<LensModel> {};

TEST_P(CameraFileLensTest, OpenCvRoundTrip) {
  CalibrationFile file;
  file.camera = Camera(GetParam());
  file.rms_px = 0.123;
  file.camera_std_dev.assign(4 + file.camera->distortion.size(), 0.5);
  const fs::path path = dir_ / "cam.yaml";
  ASSERT_TRUE(SaveOpenCvFile(path, file).ok());
  auto back = LoadCalibrationFile(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->format, CalibrationFileFormat::kOpenCv);
  ExpectSameCamera(*file.camera, *back->camera);
  EXPECT_DOUBLE_EQ(back->rms_px, 0.123);
  EXPECT_EQ(back->camera_std_dev, file.camera_std_dev);
  EXPECT_FALSE(back->right);
}

TEST_P(CameraFileLensTest, RosRoundTrip) {
  CalibrationFile file;
  file.camera = Camera(GetParam());
  file.camera_name = "gantry_cam";
  const fs::path path = dir_ / "cam_ros.yaml";
  ASSERT_TRUE(SaveRosFile(path, file).ok());
  auto back = LoadCalibrationFile(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->format, CalibrationFileFormat::kRos);
  EXPECT_EQ(back->camera_name, "gantry_cam");
  ExpectSameCamera(*file.camera, *back->camera);
  ASSERT_TRUE(back->ros_projection);
  EXPECT_GT((*back->ros_projection)(0, 0), 0.0);
}

TEST_P(CameraFileLensTest, StereoRoundTripsInBothFormats) {
  const CalibrationFile file = Stereo(GetParam());
  const fs::path cv_path = dir_ / "stereo.yaml";
  ASSERT_TRUE(SaveOpenCvFile(cv_path, file).ok());
  auto cv_back = LoadCalibrationFile(cv_path);
  ASSERT_TRUE(cv_back.ok()) << cv_back.error().message;
  ExpectSameCamera(*file.camera, *cv_back->camera);
  ExpectSameCamera(*file.right, *cv_back->right);
  EXPECT_LT((cv_back->right_from_left->translation - file.right_from_left->translation).norm(), 1e-12);
  EXPECT_LT(cv_back->right_from_left->rotation.angularDistance(file.right_from_left->rotation), 1e-12);

  auto written = SaveRosFiles(dir_ / "stereo_ros.yaml", file);
  ASSERT_TRUE(written.ok()) << written.error().message;
  ASSERT_EQ(written->size(), 2u);
  EXPECT_EQ((*written)[0].filename(), "stereo_ros_left.yaml");
  auto ros_back = LoadCalibrationFiles((*written)[0], (*written)[1]);
  ASSERT_TRUE(ros_back.ok()) << ros_back.error().message;
  ExpectSameCamera(*file.right, *ros_back->right);
  // The relative pose comes back through R1, R2 and P2's baseline.
  EXPECT_LT((ros_back->right_from_left->translation - file.right_from_left->translation).norm(), 1e-9);
  EXPECT_LT(ros_back->right_from_left->rotation.angularDistance(file.right_from_left->rotation), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(AllLenses, CameraFileLensTest,
                         ::testing::Values(LensModel::kPinhole5, LensModel::kPinhole8, LensModel::kFisheye),
                         [](const auto& info) { return std::string(LensModelName(info.param)); });

// The layout OpenCV's calibration sample writes.
constexpr const char* kOpenCvSample = R"(%YAML:1.0
---
calibration_time: "Tue Mar  5 10:12:33 2024"
nframes: 13
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 1.
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
avg_reprojection_error: 3.9259098975581364e-01
)";

TEST_F(CameraFileTest, ReadsTheOpenCvSampleLayout) {
  auto file = LoadCalibrationFile(Write("out_camera_data.yml", kOpenCvSample));
  ASSERT_TRUE(file.ok()) << file.error().message;
  ASSERT_TRUE(file->camera);
  EXPECT_EQ(file->camera->width, 640);
  EXPECT_EQ(file->camera->lens, LensModel::kPinhole5);
  EXPECT_NEAR(file->camera->fx, 535.91573396163199, 1e-9);
  EXPECT_NEAR(file->camera->cy, 235.57082909788173, 1e-9);
  EXPECT_NEAR(file->camera->distortion[4], 0.23839153080878486, 1e-12);
  EXPECT_NEAR(file->rms_px, 0.39259, 1e-4);
}

constexpr const char* kStereoIntrinsics = R"(%YAML:1.0
---
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3480326845051309e+02, 0., 3.3568643204394891e+02, 0.,
       5.3480326845051309e+02, 2.4066183054066337e+02, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 14
   dt: d
   data: [ 2.9589439552724328e-01, -1.0354662043042829e+00, 0., 0., 0.,
       0., 0., -1.5719145379061030e+00, 0., 0., 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3480326845051309e+02, 0., 3.3455744527912015e+02, 0.,
       5.3480326845051309e+02, 2.4205324573376600e+02, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 14
   dt: d
   data: [ -1.6916358306948096e-01, -1.1214173641213163e-01, 0., 0., 0.,
       0., 0., -3.5822335046881470e-01, 0., 0., 0., 0., 0., 0. ]
)";

constexpr const char* kStereoExtrinsics = R"(%YAML:1.0
---
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.9975845371004723e-01, 5.2938494283307236e-03,
       -2.1330949186915493e-02, -4.9128856780895066e-03,
       9.9982820089675861e-01, 1.7872667472018652e-02,
       2.1421899645941398e-02, -1.7763564483761034e-02,
       9.9961270582483287e-01 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -3.3385213044829633e+00, 4.8689410174702285e-02,
       -1.0575809014648452e-01 ]
)";

TEST_F(CameraFileTest, ReadsTheStereoSampleFilesTogether) {
  const fs::path intrinsics = Write("intrinsics.yml", kStereoIntrinsics);
  const fs::path extrinsics = Write("extrinsics.yml", kStereoExtrinsics);
  auto only_intrinsics = LoadCalibrationFile(intrinsics);
  ASSERT_TRUE(only_intrinsics.ok()) << only_intrinsics.error().message;
  EXPECT_FALSE(only_intrinsics->image_size_known);  // the sample does not write it
  EXPECT_EQ(only_intrinsics->camera->lens, LensModel::kPinhole8);  // 14 terms, the extras zero
  auto only_extrinsics = LoadCalibrationFile(extrinsics);
  ASSERT_TRUE(only_extrinsics.ok()) << only_extrinsics.error().message;
  EXPECT_FALSE(only_extrinsics->camera);
  auto both = LoadCalibrationFiles(extrinsics, intrinsics);  // either order
  ASSERT_TRUE(both.ok()) << both.error().message;
  ASSERT_TRUE(both->right && both->right_from_left);
  EXPECT_NEAR(both->right_from_left->translation.x(), -3.3385213044829633, 1e-12);
  EXPECT_NEAR(both->right->cx, 334.55744527912015, 1e-9);
  // No image size: ROS camera_info cannot be written, with a clear reason.
  const Status ros = SaveRosFile(dir_ / "x.yaml", *both);
  ASSERT_FALSE(ros.ok());
  EXPECT_NE(ros.error().message.find("image size"), std::string::npos);
}

// As ROS camera_calibration writes it.
constexpr const char* kRosSample = R"(image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [820.12345, 0., 320.5, 0., 819.5, 240.25, 0., 0., 1.]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.1, 0.02, 0.001, -0.0005, 0.]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1., 0., 0., 0., 1., 0., 0., 0., 1.]
projection_matrix:
  rows: 3
  cols: 4
  data: [800., 0., 320., 0., 0., 800., 240., 0., 0., 0., 1., 0.]
)";

TEST_F(CameraFileTest, ReadsRosCameraInfo) {
  auto file = LoadCalibrationFile(Write("ost.yaml", kRosSample));
  ASSERT_TRUE(file.ok()) << file.error().message;
  EXPECT_EQ(file->format, CalibrationFileFormat::kRos);
  EXPECT_EQ(file->camera_name, "narrow_stereo");
  EXPECT_DOUBLE_EQ(file->camera->fx, 820.12345);
  EXPECT_DOUBLE_EQ(file->camera->distortion[3], -0.0005);
  EXPECT_DOUBLE_EQ((*file->ros_projection)(0, 0), 800.0);
  // And converts to OpenCV and back without loss.
  ASSERT_TRUE(SaveOpenCvFile(dir_ / "converted.yaml", *file).ok());
  auto converted = LoadCalibrationFile(dir_ / "converted.yaml");
  ASSERT_TRUE(converted.ok());
  ExpectSameCamera(*file->camera, *converted->camera);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

struct BadFile {
  const char* name;
  std::string text;
  const char* message;  // a part of the expected one-line error
};

TEST_F(CameraFileTest, RejectsMalformedFilesWithOneLineMessages) {
  const std::string ros = kRosSample;
  const std::string cv = kOpenCvSample;
  const std::vector<BadFile> cases = {
      {"empty.yaml", "", "empty"},
      {"garbage.yaml", "camera_matrix: [1, 2\n  :: {{", "not valid YAML"},
      {"binary.yaml", std::string("\x89PNG\r\n\x1a\n\0\0\0", 11), "binary"},
      {"list.yaml", "- 1\n- 2\n", "not a YAML map"},
      {"ros_no_model.yaml", Replace(ros, "distortion_model: plumb_bob\n", ""), "missing distortion_model"},
      {"ros_no_k.yaml", Replace(ros, "camera_matrix:", "camera_matri:"), "holds no camera"},
      {"ros_nan.yaml", Replace(ros, "820.12345", ".nan"), "NaN"},
      {"ros_short.yaml", Replace(ros, "data: [-0.1, 0.02, 0.001, -0.0005, 0.]", "data: [-0.1, 0.02]"), "holds 2 values"},
      {"ros_shape.yaml", Replace(Replace(ros, "rows: 3\n  cols: 3\n  data: [820.12345", "rows: 2\n  cols: 3\n  data: [820.12345"),
                                 ", 0., 0., 1.]\ndistortion_model", "]\ndistortion_model"),
       "expected 3x3"},
      {"ros_model.yaml", Replace(ros, "plumb_bob", "double_sphere"), "not supported"},
      {"ros_text.yaml", Replace(ros, "820.12345", "abc"), "non-numeric"},
      {"ros_pp.yaml", Replace(ros, "320.5", "1320.5"), "outside"},
      {"ros_size.yaml", Replace(ros, "image_width: 640", "image_width: -640"), "not valid"},
      {"cv_no_d.yml", Replace(cv, "distortion_coefficients:", "distortion_coefs:"), "no distortion coefficients"},
      {"cv_nan.yml", Replace(cv, "5.3591573396163199e+02, 0., 3.42", ".Nan, 0., 3.42"), "NaN"},
      {"cv_size.yml",
       "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n"
       "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n",
       "expected 3x3"},
      {"cv_truncated.yml", cv.substr(0, cv.size() / 2), "OpenCV FileStorage"},
      {"cv_width_only.yml", Replace(cv, "image_height: 480\n", ""), "only one of image_width"},
      {"cv_nothing.yml", "%YAML:1.0\n---\nfoo: 1\n", "holds no camera"},
      {"cv_rot.yml", Replace(kStereoExtrinsics, "9.9975845371004723e-01", "1.5"), "not a rotation"},
      {"cv_rect.yml",
       std::string(kStereoExtrinsics) +
           "R1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n"
           "R2: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0.01, 0., 0., 1., 0., 0., 0., 1. ]\n"
           "P1: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d\n   data: [ 500., 0., 320., 0., 0., 500., 240., 0., 0., 0., 1., 0. ]\n"
           "P2: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d\n   data: [ 500., 0., 320., -1600., 0., 500., 240., 0., 0., 0., 1., 0. ]\n",
       "R2 is not a rotation"},
      {"cv_t_only.yml", Replace(kStereoExtrinsics, "R: !!opencv", "Rx: !!opencv"), "only one of the stereo extrinsics"},
  };
  for (const BadFile& bad : cases) {
    auto file = LoadCalibrationFile(Write(bad.name, bad.text));
    ASSERT_FALSE(file.ok()) << bad.name;
    EXPECT_NE(file.error().message.find(bad.message), std::string::npos) << bad.name << ": " << file.error().message;
    EXPECT_EQ(file.error().message.find('\n'), std::string::npos) << bad.name << ": " << file.error().message;
    EXPECT_NE(file.error().message.find(bad.name), std::string::npos) << "names the file: " << file.error().message;
  }
  auto missing = LoadCalibrationFile(dir_ / "nope.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_FALSE(LoadCalibrationFile(dir_).ok());
}

TEST_F(CameraFileTest, WritingFailsCleanly) {
  CalibrationFile empty;
  EXPECT_FALSE(SaveOpenCvFile(dir_ / "a.yaml", empty).ok());
  CalibrationFile file;
  file.camera = Camera(LensModel::kPinhole5);
  EXPECT_FALSE(SaveOpenCvFile(dir_ / "no_such_dir" / "a.yaml", file).ok());
  file.camera->fx = std::nan("");
  EXPECT_FALSE(SaveRosFile(dir_ / "b.yaml", file).ok());
  EXPECT_FALSE(fs::exists(dir_ / "b.yaml"));
}

}  // namespace
}  // namespace anthesis::calibration
