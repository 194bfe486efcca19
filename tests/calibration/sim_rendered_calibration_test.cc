// End to end on the scene renderer's chessboard views (robot/sim, tag sim-renderer-v1): ray-cast
// board images with sensor noise and known intrinsics -> detection -> calibration.
#include <gtest/gtest.h>

#include "calibration/chessboard.h"
#include "calibration/mono_calibration.h"
#include "robot/sim/chessboard_scene.h"
#include "robot/sim/renderer.h"

namespace anthesis::calibration {
namespace {

namespace sim = anthesis::robot::sim;

TEST(SimRenderedCalibration, TwentyRenderedViewsGiveTheTrueIntrinsics) {
  const CameraModel truth = CameraModel::PaperC();
  const sim::ChessboardSceneOptions scene;
  auto world = sim::MakeChessboardWorld(scene, 900);
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto renderer = sim::SceneRenderer::Create(truth);
  ASSERT_TRUE(renderer.ok());
  const ChessboardSpec board{scene.inner_cols, scene.inner_rows, scene.square_mm};
  std::vector<BoardObservation> views;
  double corner_sq = 0.0;
  int corners = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    auto pose = sim::SampleChessboardCameraPose(truth, *world->chessboard, {}, seed);
    ASSERT_TRUE(pose.ok());
    auto view = renderer->Render(*world, *pose);
    ASSERT_TRUE(view.ok() && view->truth.chessboard);
    auto d = DetectChessboard(view->image, board);
    ASSERT_TRUE(d.ok());
    if (!d->found) continue;
    const std::vector<Eigen::Vector2d>& true_corners = view->truth.chessboard->corners_px;
    ASSERT_EQ(true_corners.size(), d->corners.size());
    for (size_t c = 0; c < true_corners.size(); ++c) {
      corner_sq += (Eigen::Vector2d(d->corners[c].x, d->corners[c].y) - true_corners[c]).squaredNorm();
      ++corners;
    }
    views.push_back(BoardObservation::FromCorners("sim " + std::to_string(seed), view->image.size(), d->corners, board));
  }
  ASSERT_GE(views.size(), 18u);  // the detector finds (nearly) every rendered board
  EXPECT_LT(std::sqrt(corner_sq / corners), 0.15);  // corners in board order, subpixel
  auto result = CalibrateMono(views);
  ASSERT_TRUE(result.ok()) << result.error().message;
  const CameraModel& c = result->camera;
  EXPECT_LT(std::abs(c.fx / truth.fx - 1.0), 0.002) << c.fx;
  EXPECT_LT(std::abs(c.fy / truth.fy - 1.0), 0.002) << c.fy;
  EXPECT_LT(std::abs(c.cx - truth.cx), 3.5 * result->StdDev("cx"));
  EXPECT_LT(std::abs(c.cy - truth.cy), 3.5 * result->StdDev("cy"));
  EXPECT_LT(result->rms_px, 0.2);
}

}  // namespace
}  // namespace anthesis::calibration
