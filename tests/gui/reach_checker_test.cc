// The markers' reach checker: checks run on its worker while the caller goes on (Submit never
// waits for a check), the latest request wins (a waiting one is dropped unchecked), and its
// verdicts are the approach planner's.
#include "gui/app/reach_checker.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>

#include "robot/rig_profile.h"

namespace anthesis::gui {
namespace {

PlanningInputs InputsAtX(double x) {
  PlanningInputs inputs;
  inputs.gantry['X'] = x;
  return inputs;
}

TEST(ReachChecker, SubmitDoesNotWaitAndTheLatestRequestWins) {
  std::mutex mutex;
  std::condition_variable changed;
  bool release = false;
  std::vector<double> checked;  // the X of every check the worker ran
  ReachChecker checker([&](const PlanningInputs& inputs) {
    std::unique_lock lock(mutex);
    checked.push_back(inputs.gantry.at('X'));
    changed.notify_all();
    changed.wait(lock, [&] { return release; });  // a check that takes as long as the test wants
    return std::vector<MarkerReach>{{1, inputs.gantry.at('X') > 0.0, "verdict"}};
  });
  EXPECT_EQ(checker.Submit(InputsAtX(1.0)), 1u);
  {
    std::unique_lock lock(mutex);
    ASSERT_TRUE(changed.wait_for(lock, std::chrono::seconds(30), [&] { return !checked.empty(); }));
  }
  // The worker is inside check 1 and will stay there: these return at once all the same.
  EXPECT_EQ(checker.Submit(InputsAtX(2.0)), 2u);
  EXPECT_EQ(checker.Submit(InputsAtX(-3.0)), 3u);
  EXPECT_FALSE(checker.TakeResult().has_value());
  {
    std::lock_guard lock(mutex);
    release = true;
  }
  changed.notify_all();
  std::optional<ReachResult> last;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while ((!last || last->request != 3) && std::chrono::steady_clock::now() < deadline) {
    if (auto r = checker.TakeResult()) {
      EXPECT_NE(r->request, 2u) << "request 2 was replaced before it started";
      last = std::move(r);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(last->request, 3u);
  EXPECT_EQ(last->inputs.gantry.at('X'), -3.0);
  ASSERT_EQ(last->markers.size(), 1u);
  EXPECT_FALSE(last->markers[0].reachable);
  std::lock_guard lock(mutex);
  EXPECT_EQ(checked, (std::vector<double>{1.0, -3.0}));
  EXPECT_EQ(checker.checks_run(), 2u);
}

TEST(ReachChecker, VerdictsAreTheApproachPlannersOnThePollinator) {
  auto profile = robot::LoadRigProfile(robot::RigProfilePath("pollinator"));
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  PlanningInputs inputs;
  inputs.profile = std::make_shared<const robot::RigProfile>(std::move(profile).value());
  inputs.gantry['X'] = -2.0;
  LocatedFlower near;  // in front of the arm, facing it
  near.id = 1;
  near.located = true;
  near.pistil = Eigen::Vector3d(200.0, 550.0, 300.0);
  near.growth_axis = -Eigen::Vector3d::UnitY();
  LocatedFlower far = near;  // five metres along the row
  far.id = 2;
  far.pistil.x() += 5000.0;
  LocatedFlower not_located = near;
  not_located.id = 3;
  not_located.located = false;
  inputs.flowers = {near, far, not_located};
  const std::vector<MarkerReach> verdicts = CheckMarkerReach(inputs);
  ASSERT_EQ(verdicts.size(), 2u) << "only located flowers get a verdict";
  for (const MarkerReach& v : verdicts) {
    auto plan = PlanFlowerApproachAt(inputs, v.flower_id, inputs.gantry);
    EXPECT_EQ(v.reachable, plan.ok()) << v.flower_id;
    EXPECT_EQ(v.note, plan.ok() ? "reachable" : plan.error().message) << v.flower_id;
  }
  EXPECT_EQ(verdicts[1].flower_id, 2);
  EXPECT_FALSE(verdicts[1].reachable);
  EXPECT_FALSE(verdicts[1].note.empty());
}

}  // namespace
}  // namespace anthesis::gui
