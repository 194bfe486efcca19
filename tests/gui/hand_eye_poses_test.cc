// The hand-eye step's capture poses, planned before any move: from a rendered first view of the
// board clamped on the simulated pollinator's flange, every kept pose is inside the arm
// controller's soft limits and shows the whole board when rendered there; poses the soft limits
// or the image would refuse are left out with the reason, and too few kept poses is an error.
#include "gui/app/hand_eye_poses.h"

#include <chrono>

#include <gtest/gtest.h>

#include "calibration/chessboard.h"
#include "gui/app/frame_sources.h"
#include "robot/approach_planner.h"

namespace anthesis::gui {
namespace {

class HandEyePosesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto loaded = robot::LoadRigProfile(robot::RigProfilePath("pollinator"));
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    profile_ = std::make_shared<robot::RigProfile>(std::move(loaded).value());
    auto arm = robot::ArmKinematics::Create(profile_->arm->arm);
    ASSERT_TRUE(arm.ok());
    // The flange 660 mm in front of the carriage camera, turned towards it (as tests/gui/hand_eye_test.cc).
    Eigen::Matrix3d r;
    r.col(0) = Eigen::Vector3d::UnitX();
    r.col(1) = Eigen::Vector3d::UnitZ();
    r.col(2) = -Eigen::Vector3d::UnitY();
    const Rigid3 base_from_flange = profile_->arm->carriage_from_base.Inverse() * Rigid3(r, Eigen::Vector3d(0, 660, 600));
    const robot::JointAngles ready = robot::FromDegrees(profile_->arm->arm.ready_joints_deg);
    auto start = arm->Solve(base_from_flange * (arm->FlangePose(ready).Inverse() * arm->Forward(ready)), ready);
    ASSERT_TRUE(start.ok()) << start.error().message;
    start_ = start->q;
    gantry_ = HomePositions(*profile_);
    camera_ = *profile_->FindCamera("main");
    first_ = Render(start_);
    ASSERT_FALSE(first_.empty());
  }

  cv::Mat Render(const robot::JointAngles& q) {
    SimCameraRequest request;
    request.profile = profile_;
    request.camera = "main";
    request.fps = 0.0;
    request.position = std::make_shared<PositionBoard>();
    request.position->Set(gantry_);
    request.arm_joints = std::make_shared<PositionBoard>();
    std::array<double, 6> deg{};
    for (size_t i = 0; i < 6; ++i) deg[i] = q[i] * 180.0 / M_PI;
    request.arm_joints->Set(JointsToBoard(deg));
    SimWorld world;
    auto source = OpenFrameSource("armboard:main", request, &world);
    EXPECT_TRUE(source.ok()) << source.error().message;
    if (!source.ok()) return {};
    auto frame = (*source)->Next(std::chrono::milliseconds(20000));
    EXPECT_TRUE(frame.ok()) << frame.error().message;
    return frame.ok() ? frame->image : cv::Mat();
  }

  HandEyePlanInput Input() const {
    HandEyePlanInput input;
    input.profile = profile_;
    input.camera = camera_;
    input.model = ProfileCameraModel(camera_);
    input.board = calibration::ChessboardSpec{};
    input.board.cols = 9;
    input.board.rows = 6;
    input.board.square_mm = 25.0;
    input.first_image = first_;
    input.gantry = gantry_;
    input.start = start_;
    return input;
  }

  std::shared_ptr<robot::RigProfile> profile_;
  robot::CameraProfile camera_;
  AxisPositions gantry_;
  robot::JointAngles start_{};
  cv::Mat first_;
};

TEST_F(HandEyePosesTest, KeptPosesAreInsideTheSoftLimitsAndShowTheWholeBoard) {
  HandEyePlanInput input = Input();
  input.views = 6;
  auto plan = PlanHandEyePoses(input);
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  ASSERT_EQ(plan->poses.size(), 6u);
  EXPECT_EQ(plan->poses.front(), start_);
  const robot::ControllerProfile& arm_controller = *profile_->FindController(profile_->arm->controller);
  const calibration::ChessboardSpec board = input.board;
  for (size_t k = 1; k < plan->poses.size(); ++k) {
    const std::vector<double> axes = robot::AxesFromJoints(plan->poses[k], *profile_->arm);
    for (size_t i = 0; i < 6; ++i) {
      EXPECT_GE(axes[i], arm_controller.axes[i].min);
      EXPECT_LE(axes[i], arm_controller.axes[i].max);
    }
    // Rendered at the planned pose, the whole board is found.
    const cv::Mat view = Render(plan->poses[k]);
    auto found = calibration::DetectChessboard(view, board);
    ASSERT_TRUE(found.ok());
    EXPECT_TRUE(found->found) << "pose " << k << " loses the board";
  }
}

TEST_F(HandEyePosesTest, SoftLimitsAndTheImageLeaveCandidatesOutWithTheReason) {
  // Tight soft limits on the arm's first axis: every turn that needs it to move is left out.
  auto tight = std::make_shared<robot::RigProfile>(*profile_);
  robot::ControllerProfile* arm_controller = nullptr;
  for (auto& c : tight->controllers) {
    if (c.name == tight->arm->controller) arm_controller = &c;
  }
  ASSERT_NE(arm_controller, nullptr);
  const double at = robot::AxesFromJoints(start_, *tight->arm)[0];
  arm_controller->axes[0].min = at - 0.5;
  arm_controller->axes[0].max = at + 0.5;
  HandEyePlanInput input = Input();
  input.profile = tight;
  input.views = 20;
  auto plan = PlanHandEyePoses(input);
  std::vector<std::string> reasons;
  if (plan.ok()) {
    reasons = plan->rejected;
  } else {
    reasons = {plan.error().message};
  }
  bool soft = false;
  for (const auto& r : reasons) soft = soft || r.find("outside the soft limits") != std::string::npos;
  EXPECT_TRUE(soft) << ::testing::PrintToString(reasons);

  // Large turns: some would take the board out of the image or too oblique; said so.
  HandEyePlanInput wide = Input();
  wide.angle_deg = 40.0;
  wide.views = 20;
  auto wide_plan = PlanHandEyePoses(wide);
  std::vector<std::string> wide_reasons = wide_plan.ok() ? wide_plan->rejected : std::vector<std::string>{wide_plan.error().message};
  bool unseen = false;
  for (const auto& r : wide_reasons) {
    unseen = unseen || r.find("leave the image") != std::string::npos || r.find("obliquely") != std::string::npos;
  }
  EXPECT_TRUE(unseen) << ::testing::PrintToString(wide_reasons);

  // No board in the first view: a clear error, nothing planned.
  HandEyePlanInput blank = Input();
  blank.first_image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  auto none = PlanHandEyePoses(blank);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("not wholly in view"), std::string::npos) << none.error().message;
}

}  // namespace
}  // namespace anthesis::gui
