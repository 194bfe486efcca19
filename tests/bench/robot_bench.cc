// Rig benchmarks: arm inverse kinematics (UR closed form and damped least squares), forward
// kinematics, reachability queries, and the GRBL status parser.
//   build/bin/anthesis_benchmarks --benchmark_filter=Robot
// Targets (issue 5): IK <= 50 us median, >= 99.9 % success on random reachable poses,
// position error <= 0.01 mm, orientation error <= 0.01 deg (see the counters).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "calibration/base/timing.h"
#include "robot/arm_kinematics.h"
#include "robot/grbl_protocol.h"

namespace anthesis::robot {
namespace {

constexpr double kDeg = M_PI / 180.0;

ArmProfile DefaultArm() {
  auto arm = LoadArmProfile(ResourceDir() / "arms" / "ur5e.yaml");
  if (!arm.ok()) {
    std::fprintf(stderr, "robot_bench: %s\n", arm.error().ToString().c_str());
    std::abort();
  }
  return *arm;
}

// A non-UR table for the numeric solver: the UR5e with a bent wrist and a shoulder offset.
ArmProfile BentArm() {
  ArmProfile p = DefaultArm();
  p.ik = IkKind::kNumeric;
  p.joints[4].alpha_deg = -80.0;
  p.joints[0].a_mm = 30.0;
  return p;
}

struct Case {
  Rigid3 target;
  JointAngles seed;
};

// Random reachable poses: random joints inside the limits, through FK; the seed is the arm's
// "current" joints, up to 0.3 rad away per joint (a mission's next target from the last one).
std::vector<Case> MakeCases(const ArmKinematics& arm, int n, uint32_t seed_value, bool seed_at_ready) {
  std::mt19937 rng(seed_value);
  std::vector<Case> cases;
  for (int k = 0; k < n; ++k) {
    JointAngles q{};
    for (int i = 0; i < 6; ++i) {
      const DhJoint& j = arm.profile().joints[i];
      q[i] = std::uniform_real_distribution<double>(j.min_deg + 1.0, j.max_deg - 1.0)(rng) * kDeg;
    }
    Case c{arm.Forward(q), q};
    if (seed_at_ready) {
      c.seed = FromDegrees(arm.profile().ready_joints_deg);
    } else {
      for (double& v : c.seed) v += std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    }
    cases.push_back(c);
  }
  return cases;
}

void RunIk(benchmark::State& state, const ArmProfile& profile, bool seed_at_ready) {
  auto arm = ArmKinematics::Create(profile);
  const std::vector<Case> cases = MakeCases(*arm, 2000, 11, seed_at_ready);
  size_t i = 0;
  int solved = 0, attempts = 0;
  double worst_position = 0.0, worst_orientation = 0.0;
  for (auto _ : state) {
    const Case& c = cases[i++ % cases.size()];
    auto s = arm->Solve(c.target, c.seed);
    benchmark::DoNotOptimize(s);
    ++attempts;
    if (s.ok() && s->position_error_mm <= 0.01 && s->orientation_error_rad <= 0.01 * kDeg) {
      ++solved;
      worst_position = std::max(worst_position, s->position_error_mm);
      worst_orientation = std::max(worst_orientation, s->orientation_error_rad / kDeg);
    }
  }
  state.counters["success"] = static_cast<double>(solved) / std::max(attempts, 1);
  state.counters["worst_pos_mm"] = worst_position;
  state.counters["worst_rot_deg"] = worst_orientation;
}

void BM_RobotUrIkSolve(benchmark::State& state) { RunIk(state, DefaultArm(), false); }
BENCHMARK(BM_RobotUrIkSolve)->Unit(benchmark::kMicrosecond);

void BM_RobotUrIkSolveFromReady(benchmark::State& state) { RunIk(state, DefaultArm(), true); }
BENCHMARK(BM_RobotUrIkSolveFromReady)->Unit(benchmark::kMicrosecond);

void BM_RobotNumericIkSolve(benchmark::State& state) { RunIk(state, BentArm(), false); }
BENCHMARK(BM_RobotNumericIkSolve)->Unit(benchmark::kMicrosecond);

void BM_RobotNumericIkSolveFromReady(benchmark::State& state) { RunIk(state, BentArm(), true); }
BENCHMARK(BM_RobotNumericIkSolveFromReady)->Unit(benchmark::kMicrosecond);

// The success/error sweep with per-solve timing: 20000 random reachable poses, median and
// 99th percentile time per IK call, success rate and worst errors.
void BM_RobotUrIkSweep(benchmark::State& state) {
  auto arm = ArmKinematics::Create(DefaultArm());
  const std::vector<Case> cases = MakeCases(*arm, 20000, 23, false);
  for (auto _ : state) {
    std::vector<double> times_us;
    times_us.reserve(cases.size());
    int solved = 0;
    double worst_position = 0.0, worst_orientation = 0.0;
    for (const Case& c : cases) {
      const auto start = std::chrono::steady_clock::now();
      auto s = arm->Solve(c.target, c.seed);
      const auto end = std::chrono::steady_clock::now();
      times_us.push_back(std::chrono::duration<double, std::micro>(end - start).count());
      if (s.ok()) {
        worst_position = std::max(worst_position, s->position_error_mm);
        worst_orientation = std::max(worst_orientation, s->orientation_error_rad / kDeg);
        solved += s->position_error_mm <= 0.01 && s->orientation_error_rad <= 0.01 * kDeg;
      }
    }
    state.counters["poses"] = static_cast<double>(cases.size());
    state.counters["success"] = static_cast<double>(solved) / cases.size();
    state.counters["median_us"] = Median(times_us);
    state.counters["p99_us"] = Quantile(times_us, 0.99);
    state.counters["worst_pos_mm"] = worst_position;
    state.counters["worst_rot_deg"] = worst_orientation;
  }
}
BENCHMARK(BM_RobotUrIkSweep)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_RobotForwardKinematics(benchmark::State& state) {
  auto arm = ArmKinematics::Create(DefaultArm());
  const std::vector<Case> cases = MakeCases(*arm, 1000, 5, false);
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(arm->Forward(cases[i++ % cases.size()].seed));
}
BENCHMARK(BM_RobotForwardKinematics);

// Reachability with a given approach direction: a search over the spin about the nozzle axis.
void BM_RobotReachWithApproach(benchmark::State& state) {
  auto arm = ArmKinematics::Create(DefaultArm());
  const JointAngles ready = FromDegrees(arm->profile().ready_joints_deg);
  std::mt19937 rng(9);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> queries;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d p(std::uniform_real_distribution<double>(-600, -200)(rng),
                            std::uniform_real_distribution<double>(-400, 400)(rng),
                            std::uniform_real_distribution<double>(-100, 300)(rng));
    const Eigen::Vector3d a(std::uniform_real_distribution<double>(-1, 1)(rng),
                            std::uniform_real_distribution<double>(-1, 1)(rng), -1.0);
    queries.emplace_back(p, a.normalized());
  }
  size_t i = 0;
  int reached = 0, total = 0;
  for (auto _ : state) {
    const auto& [p, a] = queries[i++ % queries.size()];
    auto r = ReachWithApproach(*arm, p, a, ready);
    reached += r.ok();
    ++total;
    benchmark::DoNotOptimize(r);
  }
  state.counters["reachable"] = static_cast<double>(reached) / std::max(total, 1);
}
BENCHMARK(BM_RobotReachWithApproach)->Unit(benchmark::kMicrosecond);

void BM_RobotGrblStatusParse(benchmark::State& state) {
  const std::string line =
      "<Run|MPos:-123.456,-78.900,-12.345|Bf:12,87|FS:3000,0|Pn:Z|Ov:100,100,100|A:FM>";
  for (auto _ : state) benchmark::DoNotOptimize(grbl::ParseLine(line));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * line.size()));
}
BENCHMARK(BM_RobotGrblStatusParse);

}  // namespace
}  // namespace anthesis::robot
