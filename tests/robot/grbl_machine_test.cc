// The simulated GRBL controller without a pty: bytes in, simulated time, bytes out.
#include "robot/sim/grbl_machine.h"

#include <gtest/gtest.h>

#include "robot/grbl_protocol.h"
#include "tests/support/test_data.h"

namespace anthesis::robot::sim {
namespace {

using grbl::MachineState;

MachineOptions HarvesterOptions() {
  auto rig = LoadRigProfile(testing::SourceDir() / "resources" / "rigs" / "harvester.yaml");
  EXPECT_TRUE(rig.ok());
  return MachineOptions::FromProfile(*rig->FindController("gantry"));
}

// A powered-up machine without homing or soft limits, its banner already read.
GrblMachine FreeMachine() {
  MachineOptions o = HarvesterOptions();
  o.homing_enabled = false;
  o.soft_limits = false;
  GrblMachine m(o);
  m.PowerUp(0);
  m.TakeOutput();
  return m;
}

// Runs the machine for `seconds` of simulated time in 1 ms steps and returns its output lines.
std::vector<std::string> RunFor(GrblMachine& m, double seconds) {
  for (double t = 0; t < seconds; t += 0.001) m.Advance(0.001);
  std::vector<std::string> lines;
  grbl::LineAssembler assembler;
  assembler.Feed(m.TakeOutput(), lines);
  return lines;
}

bool Contains(const std::vector<std::string>& lines, const std::string& text) {
  for (const auto& l : lines) {
    if (l.find(text) != std::string::npos) return true;
  }
  return false;
}

TEST(GrblMachine, PowersUpLockedWithBannerWhenHomingIsEnabled) {
  GrblMachine m(HarvesterOptions());
  m.PowerUp(0);
  const auto lines = RunFor(m, 0.01);
  ASSERT_GE(lines.size(), 3u);
  EXPECT_EQ(lines[0], "");
  EXPECT_EQ(lines[1], "Grbl 1.1h ['$' for help]");
  EXPECT_EQ(lines[2], "[MSG:'$H'|'$X' to unlock]");
  EXPECT_EQ(m.state(), MachineState::kAlarm);
  m.Receive("G0X-10\n", 0);
  EXPECT_TRUE(Contains(RunFor(m, 0.01), "error:9"));  // G-code locked out in alarm
}

TEST(GrblMachine, HomesToTheSwitchesAndReportsMinusPulloff) {
  GrblMachine m(HarvesterOptions());
  m.PowerUp(0);
  RunFor(m, 0.01);
  m.Receive("$H\n", 0);
  const auto lines = RunFor(m, 120.0);
  EXPECT_TRUE(Contains(lines, "ok"));
  EXPECT_EQ(m.state(), MachineState::kIdle);
  EXPECT_TRUE(m.homed());
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(m.machine_position()[a], -2.0, 1e-9);
  m.Receive("?", 0);
  const auto status = RunFor(m, 0.01);
  ASSERT_FALSE(status.empty());
  auto report = grbl::ParseStatusReport(status.back());
  ASSERT_TRUE(report.ok()) << status.back();
  EXPECT_EQ(report->state, MachineState::kIdle);
  EXPECT_NEAR(report->mpos[0], -2.0, 1e-9);
  EXPECT_FALSE(report->has_pins);
}

TEST(GrblMachine, MovesWithAccelerationLimitedTiming) {
  GrblMachine m = FreeMachine();
  // 100 mm at 3000 mm/min (50 mm/s) with 250 mm/s^2: 0.2 s accelerating over 5 mm, 1.8 s
  // cruising, 0.2 s braking: 2.2 s in all.
  m.Receive("G1X-100F3000\n", 0);
  RunFor(m, 1.0);
  EXPECT_EQ(m.state(), MachineState::kRun);
  EXPECT_NEAR(m.current_speed(), 50.0, 1e-6);
  RunFor(m, 1.15);
  EXPECT_EQ(m.state(), MachineState::kRun);
  RunFor(m, 0.1);
  EXPECT_EQ(m.state(), MachineState::kIdle);
  EXPECT_NEAR(m.machine_position()[0], -100.0, 1e-9);
}

TEST(GrblMachine, FeedHoldDeceleratesAndResumes) {
  GrblMachine m = FreeMachine();
  m.Receive("G1X-200F3000\n", 0);
  RunFor(m, 1.0);
  m.Receive("!", 0);
  RunFor(m, 0.05);
  m.Receive("?", 0);
  auto lines = RunFor(m, 0.001);
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines.back().find("<Hold:1|"), std::string::npos) << lines.back();
  RunFor(m, 0.5);
  m.Receive("?", 0);
  lines = RunFor(m, 0.001);
  EXPECT_NE(lines.back().find("<Hold:0|"), std::string::npos) << lines.back();
  const double held_at = m.machine_position()[0];
  RunFor(m, 1.0);
  EXPECT_DOUBLE_EQ(m.machine_position()[0], held_at);  // holds still
  m.Receive("~", 0);
  RunFor(m, 5.0);
  EXPECT_EQ(m.state(), MachineState::kIdle);
  EXPECT_NEAR(m.machine_position()[0], -200.0, 1e-9);
}

TEST(GrblMachine, JogCancelStopsAndFlushesQueuedJogs) {
  GrblMachine m = FreeMachine();
  m.Receive("$J=G91G21X-50F3000\n$J=G91G21X-50F3000\n", 0);
  RunFor(m, 0.5);
  EXPECT_EQ(m.state(), MachineState::kJog);
  m.Receive(std::string(1, static_cast<char>(0x85)), 0);
  RunFor(m, 0.5);
  EXPECT_EQ(m.state(), MachineState::kIdle);
  EXPECT_GT(m.machine_position()[0], -60.0);  // stopped early, queued jog flushed
  EXPECT_EQ(m.planner_size(), 0u);
}

TEST(GrblMachine, SoftLimitAlarmIsCriticalUntilReset) {
  GrblMachine m(HarvesterOptions());
  m.PowerUp(0);
  RunFor(m, 0.01);
  m.Receive("$H\n", 0);
  RunFor(m, 120.0);
  m.Receive("G0X-1300\n", 0);
  auto lines = RunFor(m, 0.1);
  EXPECT_TRUE(Contains(lines, "ALARM:2"));
  EXPECT_TRUE(Contains(lines, "[MSG:Reset to continue]"));
  EXPECT_FALSE(Contains(lines, "ok"));
  m.Receive("?", 0);
  EXPECT_TRUE(RunFor(m, 0.1).empty());  // no status while waiting for the reset
  m.Receive(std::string(1, static_cast<char>(0x18)), 0);
  lines = RunFor(m, 0.01);
  EXPECT_TRUE(Contains(lines, "Grbl 1.1h"));
  EXPECT_TRUE(Contains(lines, "[MSG:'$H'|'$X' to unlock]"));
  m.Receive("$X\n", 0);
  lines = RunFor(m, 0.01);
  EXPECT_TRUE(Contains(lines, "[MSG:Caution: Unlocked]"));
  EXPECT_EQ(m.state(), MachineState::kIdle);
}

TEST(GrblMachine, JogBeyondTravelIsError15) {
  GrblMachine m(HarvesterOptions());
  m.PowerUp(0);
  RunFor(m, 0.01);
  m.Receive("$H\n", 0);
  RunFor(m, 120.0);
  m.Receive("$J=G53X10F1000\n", 0);
  EXPECT_TRUE(Contains(RunFor(m, 0.01), "error:15"));
  EXPECT_EQ(m.state(), MachineState::kIdle);
}

TEST(GrblMachine, CheckModeParsesWithoutMoving) {
  GrblMachine m(HarvesterOptions());
  m.PowerUp(0);
  RunFor(m, 0.01);
  m.Receive("$X\n$C\nG0X-10\nG1X-20\n", 0);
  auto lines = RunFor(m, 0.1);
  EXPECT_TRUE(Contains(lines, "[MSG:Enabled]"));
  EXPECT_TRUE(Contains(lines, "error:22"));  // G1 without a feed rate
  EXPECT_EQ(m.state(), MachineState::kCheck);
  EXPECT_DOUBLE_EQ(m.machine_position()[0], 0.0);
  m.Receive("$C\n", 0);
  lines = RunFor(m, 0.01);
  EXPECT_TRUE(Contains(lines, "[MSG:Disabled]"));
  EXPECT_TRUE(Contains(lines, "Grbl 1.1h"));  // leaving check mode resets
}

TEST(GrblMachine, DropsBytesBeyondTheRxBuffer) {
  MachineOptions o = HarvesterOptions();
  o.homing_enabled = false;
  GrblMachine m(o);
  m.PowerUp(0);
  m.Receive(std::string(200, 'G'), 0);
  EXPECT_EQ(m.counters().rx_overflow_bytes, 200u - 127u);
  EXPECT_EQ(m.rx_used(), 127u);
}

TEST(GrblMachine, SynchronisedMCodesRunAfterMotion) {
  GrblMachine m = FreeMachine();
  m.Receive("G1X-50F3000\nM8\nG4P0.5\nM9\n", 0);
  auto lines = RunFor(m, 0.3);
  int oks = 0;
  for (const auto& l : lines) oks += l == "ok";
  EXPECT_EQ(oks, 1);  // the move is planned, M8 waits for it to end
  EXPECT_TRUE(m.outputs().empty());
  RunFor(m, 1.0);
  ASSERT_EQ(m.outputs().size(), 1u);
  EXPECT_EQ(m.outputs()[0].output, "flood");
  EXPECT_EQ(m.outputs()[0].value, "on");
  RunFor(m, 1.0);
  ASSERT_EQ(m.outputs().size(), 2u);
  EXPECT_NEAR(m.outputs()[1].time_s - m.outputs()[0].time_s, 0.5, 0.01);  // the dwell
}

}  // namespace
}  // namespace anthesis::robot::sim
