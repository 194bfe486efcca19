#include "calibration/calibration_session.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "calibration/synthetic_views.h"

namespace anthesis::calibration {
namespace {

const ChessboardSpec kBoard{9, 6, 25.0};

Rigid3 Pose(const Eigen::Vector3d& centre, double tilt_x_deg, double tilt_y_deg) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(tilt_x_deg * M_PI / 180, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(tilt_y_deg * M_PI / 180, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  return Rigid3(r, centre - r * Eigen::Vector3d(100, 62.5, 0));
}

cv::Mat Frame(const Rigid3& pose) { return *RenderBoardImage(CameraModel::PaperC(), kBoard, pose); }

std::unique_ptr<CalibrationSession> MakeSession(bool stereo = false) {
  SessionOptions options;
  options.board = kBoard;
  options.stereo = stereo;
  auto session = CalibrationSession::Create(options);
  EXPECT_TRUE(session.ok());
  return std::move(session).value();
}

TEST(CalibrationSession, AutoCapturesAHeldBoardOnceAndThenAsksForANewPose) {
  auto session = MakeSession();
  const cv::Mat still = Frame(Pose({0, 0, 450}, 10, -15));
  std::vector<CaptureDecision> decisions;
  for (int i = 0; i < 12; ++i) {
    const FrameFeedback fb = session->ProcessFrame(still, i * 0.1);
    ASSERT_TRUE(fb.board_found) << fb.message;
    EXPECT_EQ(fb.corners.size(), 54u);
    decisions.push_back(fb.decision);
    if (fb.decision == CaptureDecision::kCaptured) {
      EXPECT_GE(fb.time_s, 0.5 - 1e-9);  // held still for half a second first
      EXPECT_EQ(fb.captured_id, 1);
    }
  }
  EXPECT_EQ(decisions.front(), CaptureDecision::kHolding);
  EXPECT_EQ(std::count(decisions.begin(), decisions.end(), CaptureDecision::kCaptured), 1);
  EXPECT_EQ(decisions.back(), CaptureDecision::kTooSimilar);
  EXPECT_EQ(session->ViewCount(), 1);
  const std::vector<CapturedView> views = session->Views();
  ASSERT_EQ(views.size(), 1u);
  EXPECT_EQ(views[0].thumbnail.cols, 160);
  const CoverageSummary coverage = session->Coverage();
  EXPECT_EQ(coverage.views, 1);
  EXPECT_NEAR(cv::sum(coverage.heat_map)[0], 54.0, 1e-9);
  EXPECT_FALSE(coverage.hint.text.empty());
}

TEST(CalibrationSession, AMovingBoardIsNotCapturedAndNoBoardIsSaid) {
  auto session = MakeSession();
  for (int i = 0; i < 8; ++i) {
    const FrameFeedback fb = session->ProcessFrame(Frame(Pose({-30.0 + 8 * i, 0, 450}, 0, 0)), i * 0.1);
    ASSERT_TRUE(fb.board_found);
    EXPECT_NE(fb.decision, CaptureDecision::kCaptured);
    EXPECT_GT(fb.motion_px, 5.0 * (i > 0));
  }
  EXPECT_EQ(session->ViewCount(), 0);
  const FrameFeedback empty = session->ProcessFrame(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)), 1.0);
  EXPECT_FALSE(empty.board_found);
  EXPECT_EQ(empty.decision, CaptureDecision::kNoBoard);
  EXPECT_FALSE(empty.message.empty());
  // Manual capture takes the last usable frame even without stillness.
  auto id = session->CaptureLastFrame();
  ASSERT_TRUE(id.ok()) << id.error().message;
  EXPECT_EQ(session->ViewCount(), 1);
  EXPECT_TRUE(session->RemoveView(*id).ok());
  EXPECT_FALSE(session->RemoveView(*id).ok());
  EXPECT_EQ(session->ViewCount(), 0);
  EXPECT_EQ(cv::sum(session->Coverage().heat_map)[0], 0.0);
}

TEST(CalibrationSession, RejectsBlurredViewsWithTheReason) {
  auto session = MakeSession();
  BoardRenderOptions render;
  render.blur_sigma_px = 4.5;
  const cv::Mat blurred = *RenderBoardImage(CameraModel::PaperC(), kBoard, Pose({0, 0, 450}, 0, 0), render);
  FrameFeedback fb;
  for (int i = 0; i < 10; ++i) fb = session->ProcessFrame(blurred, i * 0.1);
  ASSERT_TRUE(fb.board_found) << fb.message;
  EXPECT_EQ(fb.decision, CaptureDecision::kRejected);
  EXPECT_NE(fb.message.find("blurred"), std::string::npos) << fb.message;
  EXPECT_EQ(session->ViewCount(), 0);
}

// Views straight from synthetic corners, as if loaded from files.
void AddSyntheticViews(CalibrationSession* session, int count, double noise) {
  SyntheticViewOptions options;
  options.view_count = count;
  options.corner_noise_px = noise;
  options.max_tilt_deg = 40;
  options.margin_px = 30;  // clear of the border check
  auto views = MakeSyntheticViews(CameraModel::PaperC(), kBoard, options);
  ASSERT_TRUE(views.ok());
  for (const SyntheticView& v : *views) {
    ChessboardDetection d;
    d.found = true;
    d.image_size = v.observation.image_size;
    for (const Eigen::Vector2d& p : v.observation.corners_px) d.corners.emplace_back(p.x(), p.y());
    d.sharpness_px = 2.0;
    d.dark_level = 30;
    d.bright_level = 200;
    auto added = session->AddView(d, v.observation.name);
    ASSERT_TRUE(added.ok()) << added.error().message;
  }
}

TEST(CalibrationSession, SolvesOnAWorkerThreadWithProgress) {
  auto session = MakeSession();
  CalibrationJobOptions job;
  EXPECT_FALSE(session->StartSolve(job).ok());  // no views yet
  AddSyntheticViews(session.get(), 12, 0.2);
  job.folds = 3;
  ASSERT_TRUE(session->StartSolve(job).ok());
  EXPECT_FALSE(session->StartSolve(job).ok());  // one at a time
  double last_fraction = 0.0;
  bool saw_running = false;
  for (int i = 0; i < 600; ++i) {
    const SolveStatus status = session->PollSolve();
    if (status.state == SolveStatus::State::kRunning) {
      saw_running = true;
      EXPECT_GE(status.fraction, last_fraction);
      last_fraction = status.fraction;
    }
    if (status.state == SolveStatus::State::kDone || status.state == SolveStatus::State::kFailed) break;
    // The session keeps answering while the solve runs.
    EXPECT_EQ(session->ViewCount(), 12);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(saw_running);
  auto result = session->TakeSolveResult();
  ASSERT_TRUE(result.has_value());
  ASSERT_TRUE(result->ok()) << result->error().message;
  const CalibrationReport& report = result->value();
  EXPECT_LT(std::abs(report.left.calibration.camera.fx / CameraModel::PaperC().fx - 1.0), 0.01);
  EXPECT_TRUE(report.left.cross_validation.has_value());
  EXPECT_EQ(report.left.view_removal.size(), 12u);
  EXPECT_TRUE(report.left.uncertainty.has_value());
  EXPECT_EQ(session->PollSolve().state, SolveStatus::State::kIdle);
  EXPECT_FALSE(session->TakeSolveResult().has_value());
}

TEST(CalibrationSession, CancelStopsTheSolve) {
  auto session = MakeSession();
  AddSyntheticViews(session.get(), 25, 0.2);
  CalibrationJobOptions job;
  job.folds = 10;
  ASSERT_TRUE(session->StartSolve(job).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  session->CancelSolve();
  std::optional<Expected<CalibrationReport>> result;
  for (int i = 0; i < 500 && !result; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    result = session->TakeSolveResult();
  }
  ASSERT_TRUE(result.has_value());
  ASSERT_FALSE(result->ok());
  EXPECT_EQ(result->error().code, ErrorCode::kCancelled);
}

TEST(CalibrationSession, DestroyingASessionMidSolveIsSafe) {
  auto session = MakeSession();
  AddSyntheticViews(session.get(), 20, 0.2);
  ASSERT_TRUE(session->StartSolve({}).ok());
  session.reset();  // cancels and joins
  SUCCEED();
}

TEST(CalibrationSession, StereoFramesNeedTheBoardInBothImages) {
  auto session = MakeSession(true);
  const cv::Mat left = Frame(Pose({0, 0, 450}, 0, 0));
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(90));
  const FrameFeedback one_side = session->ProcessStereoFrame(left, blank, 0.0);
  EXPECT_TRUE(one_side.left_found);
  EXPECT_FALSE(one_side.board_found);
  EXPECT_NE(one_side.message.find("only in the left"), std::string::npos) << one_side.message;
  FrameFeedback both;
  for (int i = 0; i < 10; ++i) both = session->ProcessStereoFrame(left, Frame(Pose({-40, 0, 450}, 0, 0)), 0.1 * i);
  EXPECT_EQ(session->ViewCount(), 1);
  ASSERT_TRUE(session->Views()[0].right.has_value());
  EXPECT_EQ(session->ProcessFrame(left, 2.0).decision, CaptureDecision::kNoBoard);  // wrong call for stereo
}

TEST(CalibrationSession, BadOptionsAreRefused) {
  SessionOptions options;
  options.board.cols = 1;
  EXPECT_FALSE(CalibrationSession::Create(options).ok());
  options = SessionOptions{};
  options.auto_capture.still_px = 0;
  EXPECT_FALSE(CalibrationSession::Create(options).ok());
}

}  // namespace
}  // namespace anthesis::calibration
