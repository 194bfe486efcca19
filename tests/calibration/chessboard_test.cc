#include "calibration/chessboard.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "calibration/synthetic_views.h"

namespace anthesis::calibration {
namespace {

struct RenderedView {
  cv::Mat image;
  std::vector<Eigen::Vector2d> truth;
};

RenderedView Render(const ChessboardSpec& board, double tilt_deg, const BoardRenderOptions& render = {}) {
  const CameraModel camera = CameraModel::PaperC();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(tilt_deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                            Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d centre((board.cols - 1) * board.square_mm / 2, (board.rows - 1) * board.square_mm / 2, 0);
  const Rigid3 pose(r, Eigen::Vector3d(5, -8, 520) - r * centre);
  RenderedView out;
  out.image = *RenderBoardImage(camera, board, pose, render);
  for (const Eigen::Vector3d& p : board.BoardPoints()) out.truth.push_back(camera.Project(pose * p));
  return out;
}

double CornerRms(const ChessboardDetection& d, const std::vector<Eigen::Vector2d>& truth) {
  double sum = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    sum += (Eigen::Vector2d(d.corners[i].x, d.corners[i].y) - truth[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(truth.size()));
}

TEST(ChessboardSpec, ParsesAndValidates) {
  auto spec = ParseChessboardSpec("9x6", 24.5);
  ASSERT_TRUE(spec.ok());
  EXPECT_EQ(spec->cols, 9);
  EXPECT_EQ(spec->rows, 6);
  EXPECT_EQ(spec->BoardPoints().size(), 54u);
  EXPECT_DOUBLE_EQ(spec->BoardPoints()[10].x(), 24.5);  // (c=1, r=1)
  EXPECT_DOUBLE_EQ(spec->BoardPoints()[10].y(), 24.5);
  EXPECT_FALSE(ParseChessboardSpec("9x", 1).ok());
  EXPECT_FALSE(ParseChessboardSpec("9x6x2", 1).ok());
  EXPECT_FALSE(ParseChessboardSpec("1x6", 1).ok());
  EXPECT_FALSE(ParseChessboardSpec("9x6", 0).ok());
  EXPECT_FALSE(ParseChessboardSpec("9x6", std::nan("")).ok());
}

TEST(ChessboardDetection, FindsRenderedBoardWithSubpixelCorners) {
  const ChessboardSpec board{9, 6, 25.0};
  const RenderedView view = Render(board, 30.0);
  auto d = DetectChessboard(view.image, board);
  ASSERT_TRUE(d.ok()) << d.error().message;
  ASSERT_TRUE(d->found);
  EXPECT_EQ(d->detector, ChessboardDetector::kSectorBased);
  ASSERT_EQ(d->corners.size(), 54u);
  EXPECT_LT(CornerRms(*d, view.truth), 0.1);
  EXPECT_LT(d->sharpness_px, 3.0);
  EXPECT_GT(d->bright_level - d->dark_level, 100.0);
}

TEST(ChessboardDetection, ClassicFallbackAlsoGivesSubpixelCorners) {
  const ChessboardSpec board{9, 6, 25.0};
  const RenderedView view = Render(board, 20.0);
  DetectionOptions options;
  options.use_sector_based = false;
  auto d = DetectChessboard(view.image, board, options);
  ASSERT_TRUE(d.ok());
  ASSERT_TRUE(d->found);
  EXPECT_EQ(d->detector, ChessboardDetector::kClassic);
  EXPECT_LT(CornerRms(*d, view.truth), 0.15);
}

TEST(ChessboardDetection, BlurShowsInTheSharpnessScore) {
  const ChessboardSpec board{9, 6, 25.0};
  BoardRenderOptions blurred;
  blurred.blur_sigma_px = 3.0;
  auto sharp = DetectChessboard(Render(board, 10.0).image, board);
  auto soft = DetectChessboard(Render(board, 10.0, blurred).image, board);
  ASSERT_TRUE(sharp.ok() && soft.ok());
  ASSERT_TRUE(sharp->found && soft->found);
  EXPECT_GT(soft->sharpness_px, sharp->sharpness_px + 2.0);
}

TEST(ChessboardDetection, NoBoardIsAResultNotAnError) {
  const ChessboardSpec board{9, 6, 25.0};
  cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(120, 120, 120));
  auto d = DetectChessboard(blank, board);
  ASSERT_TRUE(d.ok());
  EXPECT_FALSE(d->found);
  EXPECT_TRUE(d->corners.empty());
  // The wrong pattern size is not found either.
  auto wrong = DetectChessboard(Render(board, 0.0).image, ChessboardSpec{8, 6, 25.0});
  ASSERT_TRUE(wrong.ok());
  EXPECT_FALSE(wrong->found);
}

TEST(ChessboardDetection, BadImagesAreErrors) {
  const ChessboardSpec board{9, 6, 25.0};
  EXPECT_FALSE(DetectChessboard(cv::Mat(), board).ok());
  EXPECT_EQ(DetectChessboard(cv::Mat(10, 10, CV_32F, cv::Scalar(0)), board).error().code, ErrorCode::kUnsupported);
  EXPECT_FALSE(DetectChessboard(cv::Mat(10, 10, CV_8UC1), ChessboardSpec{0, 6, 1}).ok());
}

}  // namespace
}  // namespace anthesis::calibration
