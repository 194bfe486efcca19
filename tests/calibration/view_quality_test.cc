#include "calibration/view_quality.h"

#include <gtest/gtest.h>

#include "calibration/coverage.h"
#include "calibration/synthetic_views.h"

namespace anthesis::calibration {
namespace {

const ChessboardSpec kBoard{9, 6, 25.0};

// A detection as the detector would report it, straight from a pose (no image needed).
ChessboardDetection DetectionAt(const CameraModel& camera, const Rigid3& pose, double sharpness = 2.0) {
  ChessboardDetection d;
  d.found = true;
  d.detector = ChessboardDetector::kSectorBased;
  d.image_size = cv::Size(camera.width, camera.height);
  for (const Eigen::Vector3d& p : kBoard.BoardPoints()) {
    const Eigen::Vector2d px = camera.Project(pose * p);
    d.corners.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
  }
  d.sharpness_px = sharpness;
  d.dark_level = 30;
  d.bright_level = 200;
  return d;
}

// Board centred at `centre` (camera frame, mm), rotated about the camera x then y axes.
Rigid3 Pose(const Eigen::Vector3d& centre, double tilt_x_deg, double tilt_y_deg) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(tilt_x_deg * M_PI / 180, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(tilt_y_deg * M_PI / 180, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  const Eigen::Vector3d board_centre(4 * 25.0, 2.5 * 25.0, 0);
  return Rigid3(r, centre - r * board_centre);
}

bool Has(const ViewQuality& q, ViewIssue issue) {
  for (const ViewProblem& p : q.problems) {
    if (p.issue == issue) return true;
  }
  return false;
}

TEST(ViewQuality, AFrontalSharpViewIsUsable) {
  const CameraModel camera = CameraModel::Ideal(640, 480, 640, 319.5, 239.5);
  auto q = AssessView(DetectionAt(camera, Pose({0, 0, 500}, 0, 0)), kBoard);
  ASSERT_TRUE(q.ok()) << q.error().message;
  EXPECT_TRUE(q->usable()) << q->Summary();
  EXPECT_LT(q->tilt_deg, 2.0);
  EXPECT_NEAR(q->distance, 500.0, 5.0);  // the guessed focal length is the true one here
  EXPECT_NEAR(q->square_px, 25.0 * 640 / 500, 1.0);
  EXPECT_EQ(q->Summary(), "usable");
}

TEST(ViewQuality, TiltSignsFollowTheDocumentedConvention) {
  const CameraModel camera = CameraModel::Ideal(640, 480, 640, 319.5, 239.5);
  // Rotating about +x by a negative angle moves the board's top (small y) away (larger z).
  auto top_away = AssessView(DetectionAt(camera, Pose({0, 0, 600}, -30, 0)), kBoard);
  auto right_away = AssessView(DetectionAt(camera, Pose({0, 0, 600}, 0, -30)), kBoard);
  ASSERT_TRUE(top_away.ok() && right_away.ok());
  EXPECT_NEAR(top_away->tilt_x_deg, 30.0, 1.0);
  EXPECT_NEAR(top_away->tilt_y_deg, 0.0, 1.0);
  EXPECT_NEAR(right_away->tilt_y_deg, 30.0, 1.0);
  EXPECT_NEAR(right_away->tilt_deg, 30.0, 2.0);
}

TEST(ViewQuality, RejectsHarmfulViewsWithReasons) {
  const CameraModel camera = CameraModel::Ideal(640, 480, 640, 319.5, 239.5);
  auto blurred = AssessView(DetectionAt(camera, Pose({0, 0, 500}, 0, 0), 6.5), kBoard);
  ASSERT_TRUE(blurred.ok());
  EXPECT_TRUE(Has(*blurred, ViewIssue::kTooBlurred));
  EXPECT_NE(blurred->Summary().find("6.5 px"), std::string::npos) << blurred->Summary();

  auto oblique = AssessView(DetectionAt(camera, Pose({0, 0, 700}, 0, 76)), kBoard);
  ASSERT_TRUE(oblique.ok());
  EXPECT_TRUE(Has(*oblique, ViewIssue::kTooOblique)) << oblique->Summary();

  auto far = AssessView(DetectionAt(camera, Pose({0, 0, 4000}, 0, 0)), kBoard);
  ASSERT_TRUE(far.ok());
  EXPECT_TRUE(Has(*far, ViewIssue::kTooSmall)) << far->Summary();

  // Board shifted so its outer corners are 2 px from the left edge.
  ChessboardDetection edge = DetectionAt(camera, Pose({0, 0, 500}, 0, 0));
  const float shift = edge.corners[0].x - 2.0f;
  for (cv::Point2f& p : edge.corners) p.x -= shift;
  auto at_border = AssessView(edge, kBoard);
  ASSERT_TRUE(at_border.ok());
  EXPECT_TRUE(Has(*at_border, ViewIssue::kAtImageBorder)) << at_border->Summary();

  ChessboardDetection dim = DetectionAt(camera, Pose({0, 0, 500}, 0, 0));
  dim.bright_level = dim.dark_level + 10;
  auto low = AssessView(dim, kBoard);
  ASSERT_TRUE(low.ok());
  EXPECT_TRUE(Has(*low, ViewIssue::kLowContrast));

  ChessboardDetection none;
  EXPECT_FALSE(AssessView(none, kBoard).ok());
}

TEST(ViewQuality, RenderedBlurIsCaughtButNormalFocusIsNot) {
  const CameraModel camera = CameraModel::PaperC();
  const Rigid3 pose = Pose({0, 0, 450}, 15, -10);
  for (double blur : {0.0, 1.0, 4.0}) {
    BoardRenderOptions render;
    render.blur_sigma_px = blur;
    auto image = RenderBoardImage(camera, kBoard, pose, render);
    ASSERT_TRUE(image.ok());
    auto d = DetectChessboard(*image, kBoard);
    ASSERT_TRUE(d.ok() && d->found) << "blur " << blur;
    auto q = AssessView(*d, kBoard);
    ASSERT_TRUE(q.ok());
    EXPECT_EQ(Has(*q, ViewIssue::kTooBlurred), blur > 3.0) << "blur " << blur << ": " << q->Summary();
  }
}

TEST(Coverage, BarsHeatMapNoveltyAndHints) {
  const CameraModel camera = CameraModel::PaperC();
  const cv::Size size(camera.width, camera.height);
  CoverageTracker tracker(size);
  EXPECT_EQ(tracker.NextPose().kind, PoseHint::Kind::kShowBoard);
  for (const CoverageBar& bar : tracker.Bars()) EXPECT_EQ(bar.progress, 0.0);

  const auto add = [&](const Rigid3& pose) {
    const ChessboardDetection d = DetectionAt(camera, pose);
    const ViewQuality q = *AssessView(d, kBoard);
    const ViewMetrics m = ComputeViewMetrics(d.corners, kBoard, size, q);
    const bool novel = tracker.IsNovel(m);
    if (novel) tracker.Add(m, d.corners);
    return novel;
  };
  EXPECT_TRUE(add(Pose({0, 0, 600}, 0, 0)));
  EXPECT_FALSE(add(Pose({1, 1, 601}, 0, 0)));  // the same view again
  EXPECT_NEAR(cv::sum(tracker.HeatMap())[0], 54.0, 1e-9);
  PoseHint hint = tracker.NextPose();
  EXPECT_EQ(hint.kind, PoseHint::Kind::kMoveToRegion);
  EXPECT_NE(hint.text.find("Move the board to the"), std::string::npos);

  // Fill the nine regions.
  for (double x : {-150.0, 0.0, 150.0}) {
    for (double y : {-110.0, 0.0, 110.0}) add(Pose({x, y, 520}, 0, 0));
  }
  const std::vector<CoverageBar> bars = tracker.Bars();
  ASSERT_EQ(bars.size(), 4u);
  EXPECT_EQ(bars[0].name, "X");
  EXPECT_GT(bars[0].progress, 0.9);
  EXPECT_GT(bars[1].progress, 0.9);
  EXPECT_GT(tracker.CoveredFraction(), 0.5);
  hint = tracker.NextPose();
  EXPECT_NE(hint.kind, PoseHint::Kind::kMoveToRegion) << hint.text;
  // Close-up and tilted views complete the guidance.
  add(Pose({0, 0, 260}, 0, 0));
  add(Pose({0, 0, 900}, 0, 0));
  for (double t : {35.0, -35.0}) {
    add(Pose({0, 0, 500}, t, 0));
    add(Pose({0, 0, 500}, 0, t));
  }
  hint = tracker.NextPose();
  EXPECT_TRUE(hint.kind == PoseHint::Kind::kMoreViews || hint.kind == PoseHint::Kind::kEnough) << hint.text;
  EXPECT_GT(tracker.Bars()[3].progress, 0.3);  // skew from the tilted views
}

TEST(Coverage, HintAsksForTheMissingTilt) {
  const CameraModel camera = CameraModel::PaperC();
  const cv::Size size(camera.width, camera.height);
  CoverageTracker tracker(size);
  std::vector<Rigid3> poses;
  for (double x : {-150.0, 0.0, 150.0}) {
    for (double y : {-110.0, 0.0, 110.0}) poses.push_back(Pose({x, y, 520}, 0, 0));
  }
  poses.push_back(Pose({0, 0, 300}, 0, 0));
  poses.push_back(Pose({0, 0, 900}, 0, 0));
  for (const Rigid3& pose : poses) {
    const ChessboardDetection d = DetectionAt(camera, pose);
    const ViewQuality q = *AssessView(d, kBoard);
    tracker.Add(ComputeViewMetrics(d.corners, kBoard, size, q), d.corners);
  }
  const PoseHint hint = tracker.NextPose();
  EXPECT_EQ(hint.kind, PoseHint::Kind::kTilt) << hint.text;
  EXPECT_NE(hint.text.find("top edge"), std::string::npos) << hint.text;
  EXPECT_GT(hint.tilt_x_deg, 0.0);
}

}  // namespace
}  // namespace anthesis::calibration
