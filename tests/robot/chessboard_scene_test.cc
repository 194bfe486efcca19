#include "robot/sim/chessboard_scene.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "robot/sim/renderer.h"

namespace anthesis::robot::sim {
namespace {

TEST(ChessboardTarget, CornersFollowOpenCvObjectPointOrder) {
  ChessboardTarget board;
  board.inner_cols = 4;
  board.inner_rows = 3;
  board.square_mm = 10;
  const auto corners = board.CornersInBoard();
  ASSERT_EQ(corners.size(), 12u);
  EXPECT_EQ(corners[0], Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(corners[1], Eigen::Vector3d(10, 0, 0));
  EXPECT_EQ(corners[4], Eigen::Vector3d(0, 10, 0));
  EXPECT_EQ(corners[11], Eigen::Vector3d(30, 20, 0));
  board.inner_cols = 1;
  EXPECT_FALSE(board.Validate().ok());
}

TEST(ChessboardScene, SampledPosesSeeEveryCorner) {
  auto world = MakeChessboardWorld(ChessboardSceneOptions{}, 3);
  ASSERT_TRUE(world.ok()) << world.error().message;
  const auto camera = calibration::CameraModel::PaperC();
  ChessboardPoseOptions options;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    auto pose = SampleChessboardCameraPose(camera, *world->chessboard, options, seed);
    ASSERT_TRUE(pose.ok()) << pose.error().message;
    for (const Eigen::Vector3d& c : world->chessboard->CornersInWorld()) {
      EXPECT_TRUE(camera.InImage(camera.Project(*pose * c), options.margin_px));
    }
  }
  options.min_fill = options.max_fill = 2.5;  // the board cannot fit
  options.max_attempts = 50;
  EXPECT_FALSE(SampleChessboardCameraPose(camera, *world->chessboard, options, 1).ok());
}

// The calibration engineer's check: OpenCV's detector on our rendering lands on our truth.
TEST(ChessboardScene, OpenCvFindsTheCornersWhereTheTruthSaysWithinATenthOfAPixel) {
  const auto camera = calibration::CameraModel::PaperC();
  auto renderer = SceneRenderer::Create(camera);
  ASSERT_TRUE(renderer.ok());
  double worst_mean = 0.0, worst_max = 0.0;
  int views = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    auto world = MakeChessboardWorld(ChessboardSceneOptions{}, seed);
    ASSERT_TRUE(world.ok());
    auto pose = SampleChessboardCameraPose(camera, *world->chessboard, ChessboardPoseOptions{}, seed);
    ASSERT_TRUE(pose.ok());
    auto view = renderer->Render(*world, *pose);
    ASSERT_TRUE(view.ok());
    ASSERT_TRUE(view->truth.chessboard.has_value());
    const ChessboardViewTruth& truth = *view->truth.chessboard;
    EXPECT_TRUE(truth.all_corners_in_image);
    cv::Mat gray;
    cv::cvtColor(view->image, gray, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> found;
    ASSERT_TRUE(cv::findChessboardCorners(gray, cv::Size(9, 6), found,
                                          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
        << "seed " << seed;
    cv::cornerSubPix(gray, found, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    ASSERT_EQ(found.size(), truth.corners_px.size());
    // OpenCV may start from either end of the board: match each found corner to the nearest truth.
    double sum = 0.0, max = 0.0;
    for (const cv::Point2f& p : found) {
      double best = 1e9;
      for (const Eigen::Vector2d& t : truth.corners_px) {
        best = std::min(best, std::hypot(p.x - t.x(), p.y - t.y()));
      }
      sum += best;
      max = std::max(max, best);
    }
    const double mean = sum / found.size();
    worst_mean = std::max(worst_mean, mean);
    worst_max = std::max(worst_max, max);
    ++views;
  }
  EXPECT_EQ(views, 4);
  EXPECT_LT(worst_mean, 0.1);
  EXPECT_LT(worst_max, 0.25);
  RecordProperty("worst_mean_corner_error_px", std::to_string(worst_mean));
}

}  // namespace
}  // namespace anthesis::robot::sim
