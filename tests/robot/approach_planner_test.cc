#include "robot/approach_planner.h"

#include <gtest/gtest.h>

#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct PollinatorRig {
  RigProfile rig;
  ArmKinematics arm;
};

PollinatorRig Pollinator() {
  auto rig = LoadRigProfile(testing::SourceDir() / "resources" / "rigs" / "pollinator.yaml");
  EXPECT_TRUE(rig.ok());
  auto arm = ArmKinematics::Create(rig->arm->arm);
  EXPECT_TRUE(arm.ok());
  return PollinatorRig{*rig, *arm};
}

FlowerTarget Flower() {
  FlowerTarget f;
  f.pistil_mm = Eigen::Vector3d(-450.0, -150.0, 50.0);
  f.growth_axis = Eigen::Vector3d(0.3, 0.2, 1.0).normalized();  // facing up and towards the arm
  return f;
}

TEST(ApproachPlanner, PutsTheNozzleOnTheGrowthAxisAtTheStandoff) {
  PollinatorRig s = Pollinator();
  const ApproachOptions options = ApproachOptions::FromProfile(*s.rig.pollination);
  const JointAngles ready = FromDegrees(s.rig.arm->arm.ready_joints_deg);
  auto plan = PlanApproach(s.arm, Flower(), {}, ready, options);
  ASSERT_TRUE(plan.ok()) << plan.error().ToString();
  const FlowerTarget f = Flower();
  const Rigid3 tool = s.arm.Forward(plan->spray);
  EXPECT_LT((tool.translation - (f.pistil_mm + 40.0 * f.growth_axis)).norm(), 0.01);
  EXPECT_GT(tool.RotationMatrix().col(2).dot(-f.growth_axis), std::cos(0.01 * kDeg));  // pointing at the pistil
  ASSERT_EQ(plan->approach.size(), static_cast<size_t>(options.approach_steps + 1));
  // Every approach point lies on the growth axis, the first 80 mm further out.
  for (size_t i = 0; i < plan->approach.size(); ++i) {
    const Eigen::Vector3d p = s.arm.Forward(plan->approach[i]).translation - f.pistil_mm;
    EXPECT_LT((p - p.dot(f.growth_axis) * f.growth_axis).norm(), 0.01) << i;
    EXPECT_TRUE(s.arm.WithinLimits(plan->approach[i]));
    if (i > 0) {
      for (int j = 0; j < 6; ++j) EXPECT_LT(std::fabs(plan->approach[i][j] - plan->approach[i - 1][j]), 20 * kDeg);
    }
  }
  EXPECT_NEAR((s.arm.Forward(plan->approach.front()).translation - f.pistil_mm).norm(), 120.0, 0.01);
  EXPECT_EQ(plan->retreat.front(), plan->spray);
  EXPECT_EQ(plan->retreat.back(), plan->approach.front());
}

TEST(ApproachPlanner, RefusesAPathThroughAnotherFlower) {
  PollinatorRig s = Pollinator();
  const FlowerTarget f = Flower();
  FlowerTarget blocker;
  blocker.pistil_mm = f.pistil_mm + 90.0 * f.growth_axis + Eigen::Vector3d(10, 0, 0);
  blocker.radius_mm = 25.0;
  auto plan = PlanApproach(s.arm, f, {blocker}, FromDegrees(s.rig.arm->arm.ready_joints_deg));
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(plan.error().code, ErrorCode::kUnreachable);
  EXPECT_NE(plan.error().message.find("flower 0"), std::string::npos) << plan.error().message;
  FlowerTarget aside = blocker;
  aside.pistil_mm = f.pistil_mm + Eigen::Vector3d(0, 150, 0);
  auto clear = PlanApproach(s.arm, f, {aside}, FromDegrees(s.rig.arm->arm.ready_joints_deg));
  ASSERT_TRUE(clear.ok()) << clear.error().ToString();
  EXPECT_GT(clear->min_clearance_mm, 25.0);
  EXPECT_EQ(clear->closest_flower, 0);
}

TEST(ApproachPlanner, SaysWhyAFarFlowerIsUnreachable) {
  PollinatorRig s = Pollinator();
  FlowerTarget far = Flower();
  far.pistil_mm = Eigen::Vector3d(-1500, 0, 0);
  auto plan = PlanApproach(s.arm, far, {}, FromDegrees(s.rig.arm->arm.ready_joints_deg));
  ASSERT_FALSE(plan.ok());
  EXPECT_NE(plan.error().message.find("approach point"), std::string::npos) << plan.error().message;
}

TEST(ApproachPlanner, ProgramMovesTheJointsThroughTheAxisMapping) {
  PollinatorRig s = Pollinator();
  auto plan = PlanApproach(s.arm, Flower(), {}, FromDegrees(s.rig.arm->arm.ready_joints_deg));
  ASSERT_TRUE(plan.ok());
  auto program = ApproachProgram(*plan, *s.rig.arm, *s.rig.FindController("arm"), {"M8", "G4P0.25", "M9"}, 1800);
  ASSERT_TRUE(program.ok()) << program.error().ToString();
  EXPECT_EQ(program->front(), "G21G90");
  EXPECT_EQ(program->size(), 1 + plan->approach.size() + 3 + plan->retreat.size() - 1);
  EXPECT_EQ((*program)[1].rfind("G1X", 0), 0u);
  EXPECT_NE((*program)[1].find("F1800"), std::string::npos);
  // Axis values round-trip to the joints.
  const std::vector<double> axes = AxesFromJoints(plan->spray, *s.rig.arm);
  const JointAngles back = JointsFromAxes(axes, *s.rig.arm);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(back[i], plan->spray[i], 1e-12);
}

TEST(ApproachPlanner, ConvertsFlowersFromTheCarriageFrame) {
  PollinatorRig s = Pollinator();
  FlowerTarget in_carriage;
  in_carriage.pistil_mm = Eigen::Vector3d(100, 400, 350);
  in_carriage.growth_axis = Eigen::Vector3d(0, -1, 0);  // facing the carriage
  const FlowerTarget in_base = FlowerInBase(in_carriage, s.rig.arm->carriage_from_base);
  const Eigen::Vector3d back = s.rig.arm->carriage_from_base * in_base.pistil_mm;
  EXPECT_LT((back - in_carriage.pistil_mm).norm(), 1e-9);
  EXPECT_NEAR(in_base.growth_axis.norm(), 1.0, 1e-12);
}

}  // namespace
}  // namespace anthesis::robot
