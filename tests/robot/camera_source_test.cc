#include "robot/camera_source.h"

#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "robot/capture_camera_sources.h"
#include "robot/sim_camera_source.h"
#include "robot/sim/scene_generator.h"
#include "tests/robot/sim_test_support.h"
#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// A frame whose content says which one it is: a bright square at x = 20 * index.
cv::Mat NumberedFrame(int index, cv::Size size = {160, 120}) {
  cv::Mat image(size, CV_8UC3, cv::Scalar(30, 60, 90));
  cv::rectangle(image, cv::Rect(20 * index, 40, 20, 40), cv::Scalar(255, 255, 255), cv::FILLED);
  return image;
}

// Index of the bright square in a decoded frame (robust to JPEG/MJPG compression).
int FrameIndex(const cv::Mat& image) {
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  const cv::Moments m = cv::moments(gray > 200, true);
  return m.m00 > 0 ? static_cast<int>(std::lround((m.m10 / m.m00 - 10.0) / 20.0)) : -1;
}

TEST(CameraSourceSpec, ParsesKindLocationAndOptions) {
  auto spec = ParseCameraSourceSpec("folder:/data/frames?loop&fps=12.5");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  EXPECT_EQ(spec->kind, CameraSourceKind::kImageFolder);
  EXPECT_EQ(spec->location, "/data/frames");
  EXPECT_TRUE(spec->loop);
  EXPECT_DOUBLE_EQ(spec->fps, 12.5);
  auto v4l2 = ParseCameraSourceSpec("v4l2:0?size=1280x720");
  ASSERT_TRUE(v4l2.ok());
  EXPECT_EQ(v4l2->kind, CameraSourceKind::kV4L2);
  EXPECT_EQ(v4l2->width, 1280);
  EXPECT_EQ(v4l2->height, 720);
  for (const char* bad : {"nocolon", "webcam:/dev/video0", "video:", "folder:/x?fps=fast",
                          "folder:/x?size=640", "folder:/x?rewind", "folder:/x?fps=-3"}) {
    EXPECT_FALSE(ParseCameraSourceSpec(bad).ok()) << bad;
  }
}

TEST(ImageFolderSource, DeliversTheImagesInNameOrderThenEndsOrLoops) {
  const fs::path dir = ::anthesis::testing::MakeTempDir("camera_folder");
  // Written out of order, with a grey image, a non-image file and a sub-folder to ignore.
  for (int i : {2, 0, 3, 1}) {
    cv::Mat image = NumberedFrame(i);
    if (i == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
    cv::imwrite((dir / ("frame_" + std::to_string(i) + (i == 1 ? ".jpg" : ".png"))).string(), image);
  }
  std::ofstream(dir / "notes.txt") << "not an image";
  fs::create_directory(dir / "sub.png");

  auto source = OpenCameraSource(*ParseCameraSourceSpec("folder:" + dir.string()));
  ASSERT_TRUE(source.ok()) << source.error().message;
  for (int i = 0; i < 4; ++i) {
    auto frame = (*source)->Next(milliseconds(100));
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    EXPECT_EQ(frame->image.type(), CV_8UC3);
    EXPECT_EQ(FrameIndex(frame->image), i);
    EXPECT_EQ(frame->sequence, i + 1);
  }
  EXPECT_TRUE((*source)->AtEnd());
  auto end = (*source)->Next(milliseconds(100));
  ASSERT_FALSE(end.ok());
  EXPECT_EQ(end.error().code, ErrorCode::kNotFound);

  auto looping = ImageFolderCameraSource::Open(dir, true);
  ASSERT_TRUE(looping.ok());
  std::vector<int> seen;
  for (int i = 0; i < 6; ++i) seen.push_back(FrameIndex((*looping)->Next(milliseconds(100))->image));
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 2, 3, 0, 1}));
  EXPECT_FALSE((*looping)->AtEnd());
  EXPECT_NE((*looping)->Describe().find("4 images"), std::string::npos);
}

TEST(ImageFolderSource, ACorruptImageIsReportedAndSkipped) {
  const fs::path dir = ::anthesis::testing::MakeTempDir("camera_folder_corrupt");
  cv::imwrite((dir / "a.png").string(), NumberedFrame(0));
  std::ofstream(dir / "b.png") << "garbage, not a PNG";
  cv::imwrite((dir / "c.png").string(), NumberedFrame(2));
  auto source = ImageFolderCameraSource::Open(dir);
  ASSERT_TRUE(source.ok());
  EXPECT_TRUE((*source)->Next(milliseconds(100)).ok());
  auto bad = (*source)->Next(milliseconds(100));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kParseError);
  EXPECT_NE(bad.error().message.find("b.png"), std::string::npos);
  auto next = (*source)->Next(milliseconds(100));
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(FrameIndex(next->image), 2);
}

TEST(ImageFolderSource, MissingOrEmptyFoldersAreClearErrors) {
  auto missing = ImageFolderCameraSource::Open("/nonexistent/anthesis/frames");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("/nonexistent/anthesis/frames"), std::string::npos);
  const fs::path empty = ::anthesis::testing::MakeTempDir("camera_folder_empty");
  auto none = ImageFolderCameraSource::Open(empty);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no images"), std::string::npos);
}

TEST(VideoFileSource, PlaysAnMjpgFileThenEndsOrLoops) {
  const fs::path dir = ::anthesis::testing::MakeTempDir("camera_video");
  const fs::path path = dir / "clip.avi";
  {
    cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0,
                           cv::Size(160, 120));
    ASSERT_TRUE(writer.isOpened());
    for (int i = 0; i < 5; ++i) writer.write(NumberedFrame(i));
  }
  auto source = OpenCameraSource(*ParseCameraSourceSpec("video:" + path.string()));
  ASSERT_TRUE(source.ok()) << source.error().message;
  for (int i = 0; i < 5; ++i) {
    auto frame = (*source)->Next(milliseconds(500));
    ASSERT_TRUE(frame.ok()) << i << ": " << frame.error().message;
    EXPECT_EQ(frame->image.size(), cv::Size(160, 120));
    EXPECT_EQ(FrameIndex(frame->image), i);
  }
  auto end = (*source)->Next(milliseconds(500));
  ASSERT_FALSE(end.ok());
  EXPECT_EQ(end.error().code, ErrorCode::kNotFound);
  EXPECT_TRUE((*source)->AtEnd());

  auto looping = VideoFileCameraSource::Open(path, true);
  ASSERT_TRUE(looping.ok());
  std::vector<int> seen;
  for (int i = 0; i < 7; ++i) {
    auto frame = (*looping)->Next(milliseconds(500));
    ASSERT_TRUE(frame.ok()) << frame.error().message;
    seen.push_back(FrameIndex(frame->image));
  }
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 2, 3, 4, 0, 1}));
  EXPECT_NE((*looping)->Describe().find("160x120"), std::string::npos);
}

TEST(VideoFileSource, PacesFramesAtTheRequestedRate) {
  const fs::path dir = ::anthesis::testing::MakeTempDir("camera_video_paced");
  const fs::path path = dir / "clip.avi";
  {
    cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0,
                           cv::Size(160, 120));
    for (int i = 0; i < 4; ++i) writer.write(NumberedFrame(i));
  }
  auto source = VideoFileCameraSource::Open(path, false, 50.0);  // 20 ms apart
  ASSERT_TRUE(source.ok());
  const TimestampUs start = NowUs();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE((*source)->Next(milliseconds(500)).ok());
  EXPECT_GE(NowUs() - start, 55000);  // three 20 ms gaps at least
}

TEST(VideoFileSource, MissingAndCorruptFilesAreClearErrors) {
  auto missing = VideoFileCameraSource::Open("/nonexistent/clip.avi");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  const fs::path dir = ::anthesis::testing::MakeTempDir("camera_video_bad");
  std::ofstream(dir / "junk.avi") << "this is not a video file at all";
  auto junk = VideoFileCameraSource::Open(dir / "junk.avi");
  ASSERT_FALSE(junk.ok());
  EXPECT_EQ(junk.error().code, ErrorCode::kParseError);
  EXPECT_FALSE(VideoFileCameraSource::Open(dir).ok());  // a folder
}

TEST(V4L2Source, MissingOrNonCameraDevicesAreClearErrors) {
  auto missing = OpenCameraSource(*ParseCameraSourceSpec("v4l2:/dev/video97"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("/dev/video97"), std::string::npos);
  auto by_index = V4L2CameraSource::Open("98");
  ASSERT_FALSE(by_index.ok());
  EXPECT_NE(by_index.error().message.find("/dev/video98"), std::string::npos);
  auto not_a_camera = V4L2CameraSource::Open("/dev/null");
  ASSERT_FALSE(not_a_camera.ok());
  EXPECT_EQ(not_a_camera.error().code, ErrorCode::kIoError);
}

TEST(SimulatedSource, RendersFromTheCurrentPoseWithTruth) {
  const sim::World world = sim::testing::OneFlowerWorld(vision::Species::kCantaloupe, 20.0);
  const Rigid3 start = sim::testing::TestCameraPose();
  auto source = SimulatedCameraSource::Create(world, calibration::CameraModel::PaperC(), start);
  ASSERT_TRUE(source.ok()) << source.error().message;
  auto first = (*source)->Next(milliseconds(2000));
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_EQ(first->image.type(), CV_8UC3);
  EXPECT_EQ(first->image.size(), cv::Size(640, 480));
  EXPECT_EQ(first->sequence, 1);
  EXPECT_LT((first->camera_from_world.translation - start.translation).norm(), 1e-12);
  const auto truth1 = (*source)->LastTruth();
  ASSERT_TRUE(truth1.has_value());
  const double u1 = truth1->flowers[0].pistil_px.x();

  // Follow a "gantry" that moved 20 mm along +X: the flower moves left in the image.
  Eigen::Vector3d gantry(20, 0, 0);
  (*source)->SetPoseProvider([&] {
    return Rigid3(start.rotation, start.translation - start.rotation * gantry);
  });
  auto second = (*source)->Next(milliseconds(2000));
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->sequence, 2);
  EXPECT_LT((*source)->LastTruth()->flowers[0].pistil_px.x(), u1 - 30.0);
  EXPECT_GT(cv::norm(first->image, second->image, cv::NORM_L1), 0.0);
  EXPECT_NE((*source)->Describe().find("simulated"), std::string::npos);
}

TEST(SimulatedSource, InjectedFaultsTimeOut) {
  auto source = SimulatedCameraSource::Create(
      sim::testing::OneFlowerWorld(vision::Species::kChrysanthemum), calibration::CameraModel::PaperC(),
      sim::testing::TestCameraPose());
  ASSERT_TRUE(source.ok());
  (*source)->FailNextFrames(1);
  const TimestampUs start = NowUs();
  auto lost = (*source)->Next(milliseconds(30));
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.error().code, ErrorCode::kTimeout);
  EXPECT_GE(NowUs() - start, 29000);
  EXPECT_TRUE((*source)->Next(milliseconds(2000)).ok());
  sim::World broken = sim::testing::OneFlowerWorld(vision::Species::kChrysanthemum);
  broken.flowers[0].axis_in_world = Eigen::Vector3d::Zero();
  EXPECT_FALSE(SimulatedCameraSource::Create(broken, calibration::CameraModel::PaperC(),
                                             sim::testing::TestCameraPose())
                   .ok());
}

}  // namespace
}  // namespace anthesis::robot
