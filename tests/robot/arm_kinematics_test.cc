#include "robot/arm_kinematics.h"

#include <random>
#include <regex>

#include <gtest/gtest.h>

#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

constexpr double kDeg = M_PI / 180.0;

ArmProfile Ur5e() {
  auto arm = LoadArmProfile(testing::SourceDir() / "resources" / "arms" / "ur5e.yaml");
  EXPECT_TRUE(arm.ok()) << arm.error().ToString();
  return *arm;
}

JointAngles RandomJoints(const ArmProfile& p, std::mt19937& rng, double margin_deg = 1.0) {
  JointAngles q{};
  for (int i = 0; i < 6; ++i) {
    std::uniform_real_distribution<double> d(p.joints[i].min_deg + margin_deg, p.joints[i].max_deg - margin_deg);
    q[i] = d(rng) * kDeg;
  }
  return q;
}

TEST(ArmKinematics, ForwardKinematicsOfTheUrAtZero) {
  auto arm = ArmKinematics::Create(Ur5e());
  ASSERT_TRUE(arm.ok());
  // UR5e at all-zero joints: flange at x = a2 + a3 = -817.2, y = -(d4 + d6) = -232.9,
  // z = d1 - d5 = 62.8 (UR's published zero pose), tool 120 mm further along the flange z.
  const Rigid3 flange = arm->FlangePose({0, 0, 0, 0, 0, 0});
  EXPECT_NEAR(flange.translation.x(), -817.2, 1e-9);
  EXPECT_NEAR(flange.translation.y(), -232.9, 1e-9);
  EXPECT_NEAR(flange.translation.z(), 62.8, 1e-9);
  const Rigid3 tool = arm->Forward({0, 0, 0, 0, 0, 0});
  EXPECT_NEAR((tool.translation - flange.translation).norm(), 120.0, 1e-9);
  EXPECT_NEAR((tool.translation - flange.translation).dot(flange.RotationMatrix().col(2)), 120.0, 1e-9);
}

TEST(ArmKinematics, JacobianMatchesFiniteDifferences) {
  auto arm = ArmKinematics::Create(Ur5e());
  ASSERT_TRUE(arm.ok());
  std::mt19937 rng(7);
  const JointAngles q = RandomJoints(arm->profile(), rng);
  const auto j = arm->Jacobian(q);
  const double h = 1e-7;
  for (int i = 0; i < 6; ++i) {
    JointAngles qp = q, qm = q;
    qp[i] += h;
    qm[i] -= h;
    const Eigen::Vector3d dp = (arm->Forward(qp).translation - arm->Forward(qm).translation) / (2 * h);
    EXPECT_NEAR((dp - j.block<3, 1>(0, i)).norm(), 0.0, 1e-4) << "joint " << i;
  }
}

TEST(ArmKinematics, AnalyticIkRecoversRandomPosesWithinTolerance) {
  auto arm = ArmKinematics::Create(Ur5e());
  ASSERT_TRUE(arm.ok());
  std::mt19937 rng(42);
  const int n = 5000;
  int solved = 0;
  int original_found = 0;
  double worst_position = 0.0, worst_orientation = 0.0;
  for (int k = 0; k < n; ++k) {
    const JointAngles truth = RandomJoints(arm->profile(), rng);
    const Rigid3 target = arm->Forward(truth);
    // Seed: the arm's current joints, a little away from the answer (as in a mission).
    JointAngles seed = truth;
    for (double& v : seed) v += std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    auto s = arm->Solve(target, seed);
    if (!s.ok()) continue;
    ++solved;
    worst_position = std::max(worst_position, s->position_error_mm);
    worst_orientation = std::max(worst_orientation, s->orientation_error_rad);
    EXPECT_TRUE(arm->WithinLimits(s->q));
    // The chosen solution is at least as near the seed as the original joints are.
    double truth_to_seed = 0.0;
    for (int i = 0; i < 6; ++i) truth_to_seed = std::max(truth_to_seed, std::fabs(truth[i] - seed[i]));
    original_found += s->distance_to_seed <= truth_to_seed + 1e-9;
  }
  const double success = static_cast<double>(solved) / n;
  std::printf("[ measured ] UR IK on %d random reachable poses: success %.4f, worst %.2e mm, %.2e deg, "
              "nearest-to-seed %.4f\n",
              n, success, worst_position, worst_orientation / kDeg, static_cast<double>(original_found) / n);
  EXPECT_GE(success, 0.999);
  EXPECT_LE(worst_position, 0.01);
  EXPECT_LE(worst_orientation / kDeg, 0.01);
  EXPECT_EQ(original_found, solved);
}

TEST(ArmKinematics, SolveAllFindsTheEightUrBranches) {
  ArmProfile p = Ur5e();
  for (auto& j : p.joints) {
    j.min_deg = -360;
    j.max_deg = 360;
  }
  auto arm = ArmKinematics::Create(p);
  ASSERT_TRUE(arm.ok());
  const JointAngles truth = FromDegrees({20, -70, 80, -60, 50, 30});
  const auto all = arm->SolveAll(arm->Forward(truth), truth);
  ASSERT_EQ(all.size(), 8u);
  for (const auto& s : all) {
    EXPECT_LT(s.position_error_mm, 1e-6);
    EXPECT_LT(s.orientation_error_rad, 1e-9);
  }
  EXPECT_LT(all.front().distance_to_seed, 1e-9);
}

TEST(ArmKinematics, WristSingularityKeepsTheSeedsWristAngle) {
  auto arm = ArmKinematics::Create(Ur5e());
  ASSERT_TRUE(arm.ok());
  const JointAngles truth = FromDegrees({10, -80, 70, -40, 0, 25});  // joint 5 at 0: singular
  const JointAngles seed = FromDegrees({12, -78, 72, -42, 2, 20});
  auto s = arm->Solve(arm->Forward(truth), seed);
  ASSERT_TRUE(s.ok()) << s.error().ToString();
  EXPECT_LT(s->position_error_mm, 0.01);
  EXPECT_LT(s->orientation_error_rad, 0.01 * kDeg);
  EXPECT_NEAR(s->q[5], seed[5], 1e-9);  // the free wrist rotation stays where it was
}

TEST(ArmKinematics, UnreachablePosesSayWhy) {
  auto arm = ArmKinematics::Create(Ur5e());
  ASSERT_TRUE(arm.ok());
  const Rigid3 far(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2000, 0, 0));
  auto s = arm->Solve(far, FromDegrees(arm->profile().ready_joints_deg));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kUnreachable);
  EXPECT_NE(s.error().message.find("reach"), std::string::npos);
  const Rigid3 nan(Eigen::Quaterniond::Identity(), Eigen::Vector3d(NAN, 0, 0));
  EXPECT_EQ(arm->Solve(nan, {}).error().code, ErrorCode::kInvalidArgument);
}

TEST(ArmKinematics, NumericIkSolvesANonUrTable) {
  ArmProfile p = Ur5e();
  p.ik = IkKind::kNumeric;
  p.joints[4].alpha_deg = -80.0;  // a bent wrist: no closed form
  p.joints[0].a_mm = 30.0;
  auto arm = ArmKinematics::Create(p);
  ASSERT_TRUE(arm.ok());
  std::mt19937 rng(3);
  const int n = 300;
  int solved = 0;
  double worst_position = 0.0, worst_orientation = 0.0;
  for (int k = 0; k < n; ++k) {
    const JointAngles truth = RandomJoints(p, rng, 5.0);
    JointAngles seed = truth;
    for (double& v : seed) v += std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    auto s = arm->Solve(arm->Forward(truth), seed);
    if (!s.ok()) continue;
    ++solved;
    worst_position = std::max(worst_position, s->position_error_mm);
    worst_orientation = std::max(worst_orientation, s->orientation_error_rad);
  }
  std::printf("[ measured ] numeric IK on %d random poses: success %.4f, worst %.2e mm, %.2e deg\n", n,
              static_cast<double>(solved) / n, worst_position, worst_orientation / kDeg);
  EXPECT_GE(static_cast<double>(solved) / n, 0.99);
  EXPECT_LE(worst_position, 0.01);
  EXPECT_LE(worst_orientation / kDeg, 0.01);
}

TEST(ArmKinematics, ReachWithApproachFindsASpinAboutTheNozzleAxis) {
  auto arm = ArmKinematics::Create(Ur5e());
  ASSERT_TRUE(arm.ok());
  const JointAngles ready = FromDegrees(arm->profile().ready_joints_deg);
  const Eigen::Vector3d point(-400, -200, 150);
  const Eigen::Vector3d approach = Eigen::Vector3d(-0.3, -0.2, -1.0).normalized();
  auto r = ReachWithApproach(*arm, point, approach, ready);
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  const Rigid3 tool = arm->Forward(r->solution.q);
  EXPECT_LT((tool.translation - point).norm(), 0.01);
  EXPECT_GT(tool.RotationMatrix().col(2).dot(approach), std::cos(0.01 * kDeg));
  auto out = ReachWithApproach(*arm, Eigen::Vector3d(3000, 0, 0), approach, ready);
  EXPECT_FALSE(out.ok());
  EXPECT_EQ(out.error().code, ErrorCode::kUnreachable);
}

}  // namespace
}  // namespace anthesis::robot
