// The GRBL client against the emulator over real pseudo-terminals (label: integration).
// Simulated time runs faster than real time (EmulatorOptions::time_scale) to keep runs short;
// every wait has a timeout.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <mutex>
#include <set>
#include <thread>

#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "calibration/base/timing.h"
#include "robot/frame.h"
#include "robot/approach_planner.h"
#include "robot/end_effector.h"
#include "robot/grbl_client.h"
#include "robot/serial_port.h"
#include "robot/sim/grbl_emulator.h"
#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

using grbl::LineOutcome;
using grbl::MachineState;
using sim::GrblEmulator;

bool WaitFor(const std::function<bool()>& done, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done();
}

CommandResult Await(const CommandFuture& f, int timeout_ms = 20000) {
  if (f.wait_for(std::chrono::milliseconds(timeout_ms)) != std::future_status::ready) {
    CommandResult r;
    r.failure = MakeError(ErrorCode::kTimeout, "test wait timed out");
    return r;
  }
  return f.get();
}

ControllerProfile Gantry() {
  auto rig = LoadRigProfile(testing::SourceDir() / "resources" / "rigs" / "harvester.yaml");
  EXPECT_TRUE(rig.ok());
  return *rig->FindController("gantry");
}

class GrblIntegration : public ::testing::Test {
 protected:
  void StartEmulator(double time_scale, const ControllerProfile& profile = Gantry()) {
    profile_ = profile;
    sim::EmulatorOptions options;
    options.machine = sim::MachineOptions::FromProfile(profile_);
    options.time_scale = time_scale;
    dir_ = testing::MakeTempDir("grbl");
    options.pty_link = (dir_ / "gantry.pty").string();
    emulator_ = std::make_unique<GrblEmulator>(options);
    ASSERT_TRUE(emulator_->Start().ok());
  }

  void Connect(int response_timeout_ms = 3000) {
    GrblClientOptions options = GrblClientOptions::FromProfile(profile_, emulator_->port());
    options.response_timeout_ms = response_timeout_ms;
    auto client = GrblClient::Open(options);
    ASSERT_TRUE(client.ok()) << client.error().ToString();
    client_ = std::move(client).value();
    const Status ready = client_->WaitReady(5000);
    ASSERT_TRUE(ready.ok()) << ready.error().ToString();
  }

  void HomeMachine() {
    const CommandResult homed = Await(client_->Home(), 30000);
    ASSERT_TRUE(homed.ok) << homed.Describe() << " " << client_->Snapshot().messages.back();
    ASSERT_TRUE(client_->WaitIdle(5000).ok());
  }

  // Every jog cancel the client sent (the stop's, and the re-cancel after late jog lines) has
  // reached the controller, so a later cancel is the next stop's. Under load these can lag.
  void WaitLastJogStopDelivered() {
    ASSERT_TRUE(WaitFor([&] {
      const MachineSnapshot c = client_->Snapshot();
      if (c.jog_stopping) return false;
      const auto& received = emulator_->Snapshot().counters.realtime;
      const auto it = received.find(grbl::realtime::kJogCancel);
      return (it == received.end() ? 0 : it->second) >= c.jog_cancels_sent;
    }, 10000)) << "the last jog cancel never reached the controller";
  }

  void TearDown() override {
    if (client_) client_->Close();
    if (emulator_) emulator_->Stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  ControllerProfile profile_;
  std::filesystem::path dir_;
  std::unique_ptr<GrblEmulator> emulator_;
  std::unique_ptr<GrblClient> client_;
};

TEST_F(GrblIntegration, ConnectsToALockedControllerAndHomes) {
  StartEmulator(40.0);
  Connect();
  MachineSnapshot s = client_->Snapshot();
  EXPECT_EQ(s.link, LinkState::kReady);
  EXPECT_EQ(s.state, MachineState::kAlarm);  // homing enabled: alarm lock at power-up
  EXPECT_NE(s.firmware.find("Grbl 1.1"), std::string::npos) << s.firmware;
  EXPECT_FALSE(s.homed);
  // Nothing moves before homing.
  const CommandResult refused = Await(client_->MoveTo({{'X', -100.0}}));
  EXPECT_FALSE(refused.ok);
  EXPECT_EQ(refused.outcome, LineOutcome::kNotSent);
  HomeMachine();
  s = client_->Snapshot();
  EXPECT_TRUE(s.homed);
  EXPECT_EQ(s.state, MachineState::kIdle);
  ASSERT_EQ(s.mpos.size(), 3u);
  for (double v : s.mpos) EXPECT_NEAR(v, -2.0, 1e-3);
  EXPECT_EQ(s.rx_buffer_bytes, 128);  // learnt from [OPT:VM,15,128]
  const CommandResult moved = Await(client_->MoveTo({{'X', -300.0}, {'Y', -200.0}}, 4000.0));
  ASSERT_TRUE(moved.ok) << moved.Describe();
  ASSERT_TRUE(client_->WaitIdle(10000).ok());
  s = client_->Snapshot();
  EXPECT_NEAR(s.mpos[0], -300.0, 1e-3);
  EXPECT_NEAR(s.mpos[1], -200.0, 1e-3);
}

TEST_F(GrblIntegration, ReadsAndWritesSettings) {
  StartEmulator(40.0);
  Connect();
  auto settings = ParseSettings(Await(client_->ReadSettings()));
  ASSERT_TRUE(settings.ok()) << settings.error().ToString();
  EXPECT_EQ(settings->at(130), "1200.000");
  EXPECT_EQ(settings->at(22), "1");
  const CommandResult written = Await(client_->WriteSetting(110, 4500));
  ASSERT_TRUE(written.ok) << written.Describe();
  settings = ParseSettings(Await(client_->ReadSettings()));
  ASSERT_TRUE(settings.ok());
  EXPECT_EQ(settings->at(110), "4500.000");
  const CommandResult bad = Await(client_->Send("$999=1"));
  EXPECT_EQ(bad.error_code, 3);
  const CommandResult params = Await(client_->ReadParameters());
  ASSERT_TRUE(params.ok);
  EXPECT_GE(params.lines.size(), 10u);
  EXPECT_EQ(params.lines.front().rfind("[G54:", 0), 0u);
  const CommandResult gc = Await(client_->ReadParserState());
  ASSERT_TRUE(gc.ok);
  ASSERT_EQ(gc.lines.size(), 1u);
  EXPECT_EQ(gc.lines[0].rfind("[GC:G0 G54 G17 G21 G90 G94", 0), 0u) << gc.lines[0];
}

TEST_F(GrblIntegration, StreamsFiveHundredLinesWithoutOverflowOrLoss) {
  StartEmulator(50.0);
  Connect();
  HomeMachine();
  std::vector<std::string> program;
  for (int i = 1; i <= 500; ++i) {
    char line[96];
    if (i % 50 == 0) {
      std::snprintf(line, sizeof(line), "N%d M8 (spray on)", i);
    } else if (i % 50 == 1 && i > 1) {
      std::snprintf(line, sizeof(line), "N%d M9", i);
    } else {
      const double x = -20.0 - 0.5 * i;
      const double y = -20.0 - 30.0 * ((i % 4) / 3.0);
      std::snprintf(line, sizeof(line), "N%d G1 X%.3f Y%.3f F6000", i, x, y);
    }
    program.push_back(line);
  }
  auto id = client_->StreamProgram(program);
  ASSERT_TRUE(id.ok()) << id.error().ToString();
  ASSERT_TRUE(WaitFor([&] {
    auto p = client_->GetProgram(*id);
    return p && p->state != ProgramState::kRunning;
  }, 60000));
  const ProgramStatus status = *client_->GetProgram(*id);
  EXPECT_EQ(status.state, ProgramState::kDone) << status.message;
  EXPECT_EQ(status.answered, 500u);
  ASSERT_TRUE(client_->WaitIdle(20000).ok());
  const auto snap = emulator_->Snapshot();
  EXPECT_EQ(snap.counters.rx_overflow_bytes, 0u);
  EXPECT_LE(snap.counters.max_rx_used, 127u);
  const MachineSnapshot s = client_->Snapshot();
  EXPECT_LE(s.max_bytes_in_flight, 127u);
  EXPECT_GT(s.max_bytes_in_flight, 80u);  // the buffer was really kept full (not line by line)
  // Every line ran once, in order.
  std::vector<long> numbers;
  for (const auto& e : emulator_->Executed()) {
    if (e.line_number > 0) numbers.push_back(e.line_number);
  }
  ASSERT_EQ(numbers.size(), 500u);
  for (int i = 0; i < 500; ++i) EXPECT_EQ(numbers[i], i + 1);
  EXPECT_NEAR(s.mpos[0], -20.0 - 0.5 * 499, 1e-3);
}

// How late this machine wakes threads up: the p95 oversleep of 1 ms sleeps, in ms. On a
// healthy machine it is well under a millisecond; a machine shared by many busy processes can
// delay any thread by tens of milliseconds, which no user-space dead-man can beat.
class SchedulerProbe {
 public:
  SchedulerProbe() : thread_([this] {
      while (!stop_) {
        const int64_t before = NowUs();
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::lock_guard lock(mutex_);
        late_ms_.push_back((NowUs() - before) / 1000.0 - 1.0);
      }
    }) {}
  ~SchedulerProbe() {
    stop_ = true;
    thread_.join();
  }
  double QuantileMs(double q) {
    std::lock_guard lock(mutex_);
    return Quantile(late_ms_, q);
  }

 private:
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<double> late_ms_;
  std::thread thread_;
};

// How late a byte written to a pseudo-terminal reaches its other end meanwhile. Under CPU
// overload the kernel's tty buffer work (a kworker) runs late and a reader's poll() waits for it,
// for hundreds of ms at times, while sleeping threads wake on time: that delay is the transport's,
// not the client's (a real USB serial adapter does not pass received bytes through this path).
class PtyProbe {
 public:
  PtyProbe() {
    ok_ = ::openpty(&master_, &slave_, nullptr, nullptr, nullptr) == 0;
    if (!ok_) return;
    termios raw{};
    ::tcgetattr(slave_, &raw);
    ::cfmakeraw(&raw);
    ::tcsetattr(slave_, TCSANOW, &raw);
    thread_ = std::thread([this] {
      char byte = 'p';
      while (!stop_) {
        const int64_t sent = NowUs();
        if (::write(slave_, &byte, 1) != 1) break;
        pollfd p{master_, POLLIN, 0};
        if (::poll(&p, 1, 5000) == 1 && ::read(master_, &byte, 1) == 1) {
          std::lock_guard lock(mutex_);
          late_ms_.push_back((NowUs() - sent) / 1000.0);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    });
  }
  ~PtyProbe() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (ok_) {
      ::close(master_);
      ::close(slave_);
    }
  }
  double QuantileMs(double q) {
    std::lock_guard lock(mutex_);
    return late_ms_.empty() ? 0.0 : Quantile(late_ms_, q);
  }

 private:
  bool ok_ = false;
  int master_ = -1;
  int slave_ = -1;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<double> late_ms_;
  std::thread thread_;
};

TEST_F(GrblIntegration, ContinuousJogStopsWithin50msOfReleaseAndMissedHeartbeat) {
  StartEmulator(5.0);
  Connect();
  HomeMachine();
  // The trials wander (each jog's length depends on how the threads are scheduled), and from the
  // home position (X=-2, 2 mm from the X+ limit) a slow trial once reached the limit, where a
  // heartbeat trial starts at it and measures no running jog. From mid-travel 10 trials stay
  // hundreds of mm away from both limits; jogs at a limit have their own tests below.
  ASSERT_TRUE(Await(client_->MoveTo({{'X', -300.0}})).ok);
  ASSERT_TRUE(client_->WaitIdle(10000).ok());
  SchedulerProbe probe;
  PtyProbe pty_probe;
  std::vector<double> release_latency_ms, release_sent_ms;      // at the emulator / leaving the client
  std::vector<double> heartbeat_latency_ms, heartbeat_sent_ms;
  for (int trial = 0; trial < 10; ++trial) {
    const double direction = trial % 2 == 0 ? -1.0 : 1.0;
    // Release: the GUI's key-up, while the jog runs.
    ASSERT_NO_FATAL_FAILURE(WaitLastJogStopDelivered());
    const double before = emulator_->Snapshot().last_jog_cancel_s;
    ASSERT_TRUE(WaitFor([&] { return client_->JogStart({{'X', direction}}).ok(); }, 10000));
    const int64_t start = NowUs();
    while (NowUs() - start < 200000 || client_->Snapshot().state != MachineState::kJog) {
      client_->JogHeartbeat();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      ASSERT_LT(NowUs() - start, 3000000) << "the jog did not start";
    }
    const int64_t released = NowUs();
    client_->JogStop();
    ASSERT_TRUE(WaitFor([&] { return emulator_->Snapshot().last_jog_cancel_s > before; }, 10000));
    release_latency_ms.push_back((emulator_->Snapshot().last_jog_cancel_s * 1e6 - released) / 1000.0);
    release_sent_ms.push_back((client_->Snapshot().last_jog_cancel_sent_us - released) / 1000.0);
    ASSERT_TRUE(client_->WaitIdle(5000).ok());
    // Stopped for good: no jog increment left in GRBL's buffer restarts the motion.
    const double stopped_at = emulator_->Snapshot().machine_position[0];
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_DOUBLE_EQ(emulator_->Snapshot().machine_position[0], stopped_at);
    EXPECT_EQ(emulator_->Snapshot().state, MachineState::kIdle);
    // Missed heartbeat: the GUI froze; the jog must stop by itself.
    // The release's re-cancel (after late jog lines) must not be taken for this stop's cancel.
    ASSERT_NO_FATAL_FAILURE(WaitLastJogStopDelivered());
    const double before_hb = emulator_->Snapshot().last_jog_cancel_s;
    int64_t last_beat = 0;  // taken before JogStart stamps its heartbeat: the deadline is never late
    ASSERT_TRUE(WaitFor([&] {
      last_beat = NowUs();
      return client_->JogStart({{'X', direction}}).ok();
    }, 10000));
    ASSERT_TRUE(WaitFor([&] { return emulator_->Snapshot().last_jog_cancel_s > before_hb; }, 10000));
    const double deadline_us = last_beat + profile_.jog.heartbeat_timeout_ms * 1000.0;
    heartbeat_latency_ms.push_back((emulator_->Snapshot().last_jog_cancel_s * 1e6 - deadline_us) / 1000.0);
    heartbeat_sent_ms.push_back((client_->Snapshot().last_jog_cancel_sent_us - deadline_us) / 1000.0);
    if (heartbeat_sent_ms.back() < -1.0) {  // a cancel before the deadline: say which one
      std::string log;
      for (const auto& m : client_->Snapshot().messages) log += "\n  " + m;
      ADD_FAILURE() << "trial " << trial << ": a jog cancel went out " << -heartbeat_sent_ms.back()
                    << " ms before the heartbeat deadline; the client's recent messages:" << log;
    }

    ASSERT_TRUE(client_->WaitIdle(5000).ok());
  }
  auto max_of = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  const double late_p95 = probe.QuantileMs(0.95);
  const double late_max = probe.QuantileMs(1.0);
  std::printf("[ measured ] jog cancel after release: sent by the client median %.2f ms, max %.2f ms; "
              "received by the controller median %.2f ms, max %.2f ms (n=%zu)\n",
              Median(release_sent_ms), max_of(release_sent_ms), Median(release_latency_ms),
              max_of(release_latency_ms), release_latency_ms.size());
  std::printf("[ measured ] jog cancel after a missed heartbeat (past the %d ms deadline): sent median %.2f ms, "
              "max %.2f ms; received median %.2f ms, max %.2f ms (n=%zu)\n",
              profile_.jog.heartbeat_timeout_ms, Median(heartbeat_sent_ms), max_of(heartbeat_sent_ms),
              Median(heartbeat_latency_ms), max_of(heartbeat_latency_ms), heartbeat_latency_ms.size());
  std::printf("[ measured ] thread wake-up lateness on this machine meanwhile: p95 %.2f ms, max %.2f ms\n",
              late_p95, late_max);
  const double pty_p95 = pty_probe.QuantileMs(0.95);
  const double pty_max = pty_probe.QuantileMs(1.0);
  std::printf("[ measured ] one byte through a pseudo-terminal meanwhile: p95 %.2f ms, max %.2f ms\n", pty_p95, pty_max);
  EXPECT_GE(*std::min_element(heartbeat_sent_ms.begin(), heartbeat_sent_ms.end()), -1.0);  // never early
  // The medians are held to 50 ms plus the wake-up lateness threads here suffered at the same
  // time (the probe's p95, about 0 on an idle machine; x3 for the hops: client thread, pty,
  // emulator thread), which measures the machine's load, not the client; plus the
  // pseudo-terminal's own delay meanwhile (writes into it can wait too).
  const double load_allowance_ms = late_p95 < 5.0 ? 0.0 : 3.0 * late_p95;
  const double pty_allowance_ms = pty_p95 < 5.0 ? 0.0 : pty_p95;
  EXPECT_LT(Median(release_sent_ms), 50.0 + load_allowance_ms + pty_allowance_ms);
  EXPECT_LT(Median(heartbeat_sent_ms), 50.0 + load_allowance_ms + pty_allowance_ms);
  EXPECT_LT(Median(release_latency_ms), 50.0 + load_allowance_ms + pty_allowance_ms);
  EXPECT_LT(Median(heartbeat_latency_ms), 50.0 + load_allowance_ms + pty_allowance_ms);
  if (late_max < 20.0 && pty_max < 20.0) {
    EXPECT_LT(max_of(release_sent_ms), 50.0);
    EXPECT_LT(max_of(heartbeat_sent_ms), 50.0);
    EXPECT_LT(max_of(release_latency_ms), 50.0);
    EXPECT_LT(max_of(heartbeat_latency_ms), 50.0);
  } else if (late_max < 20.0) {
    // A write into a pseudo-terminal can wait as long as a read (the tty layer's buffer work).
    std::printf("[ note     ] a byte took %.0f ms through a pseudo-terminal: maxima not checked\n", pty_max);
  } else {
    // Every thread here was held up by up to late_max ms at some point: the maxima measure the
    // machine's load, not the client, so only the medians are held to the 50 ms target then.
    std::printf("[ note     ] machine overloaded (a thread woke %.0f ms late): maxima not checked\n", late_max);
  }
}

// Puts the carriage at `x` (machine mm) and lets the client learn it from a status report, as
// after any jog: the report has 3 decimals, so the client's position is rounded (-0.0006 reads
// -0.001), which is all a client can know of a real GRBL's position too.
void MoveAndResyncX(GrblClient& client, double x) {
  char line[64];
  std::snprintf(line, sizeof(line), "G53 G1 X%.4f F1000", x);
  auto id = client.StreamProgram({line});
  ASSERT_TRUE(id.ok()) << id.error().ToString();
  ASSERT_TRUE(client.WaitIdle(5000).ok());
  ASSERT_TRUE(client.CancelProgram(*id).ok());  // nothing left to cancel; the position resyncs
  ASSERT_TRUE(WaitFor([&] { return !client.Snapshot().position_settling; }, 5000));
}

bool AnyMessageHas(const MachineSnapshot& s, const std::string& text) {
  return std::any_of(s.messages.begin(), s.messages.end(),
                     [&](const std::string& m) { return m.find(text) != std::string::npos; });
}

// The root cause of the dead-man test's "never early" failure: a continuous jog started 0.6 um
// inside the X+ soft limit, where the client believed -0.001 (the report's rounding), sent
// X+0.001, GRBL refused it (error:15, past the travel by 0.4 um) and the refused-increment rule
// stopped the jog 4 ms after it started. The jog must hold at the limit instead, until released.
TEST_F(GrblIntegration, ContinuousJogStartedAtASoftLimitHoldsThereUntilReleased) {
  StartEmulator(40.0);
  Connect();
  HomeMachine();
  ASSERT_NO_FATAL_FAILURE(MoveAndResyncX(*client_, -0.0006));
  ASSERT_NEAR(client_->Snapshot().mpos[0], -0.001, 1e-9);  // as reported; the machine is at -0.0006
  const uint64_t cancels = client_->Snapshot().jog_cancels_sent;
  const uint64_t lines = emulator_->Snapshot().counters.lines_received;
  ASSERT_TRUE(client_->JogStart({{'X', 1.0}}).ok());
  const int64_t start = NowUs();
  while (NowUs() - start < 300000) {  // twice the heartbeat timeout, with heartbeats
    client_->JogHeartbeat();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const MachineSnapshot s = client_->Snapshot();
  std::string log;
  for (const auto& m : s.messages) log += "\n  " + m;
  EXPECT_TRUE(s.jogging) << "the jog stopped by itself:" << log;
  EXPECT_EQ(s.jog_cancels_sent, cancels) << log;
  EXPECT_FALSE(AnyMessageHas(s, "error:15")) << log;
  EXPECT_EQ(emulator_->Snapshot().counters.lines_received, lines) << "nothing to send at the limit";
  EXPECT_LE(emulator_->Snapshot().machine_position[0], 0.0);
  client_->JogStop();
  ASSERT_TRUE(client_->WaitIdle(5000).ok());
  ASSERT_TRUE(WaitFor([&] { return !client_->Snapshot().position_settling; }, 5000));
  // The same for a step jog: clamped (to nothing here), never refused by the controller.
  const CommandResult step = Await(client_->JogStep({{'X', 5.0}}));
  EXPECT_EQ(step.error_code, 0) << step.Describe();
  EXPECT_EQ(step.failure.code, ErrorCode::kUnreachable) << step.Describe();
  // Away from the limit still works.
  ASSERT_TRUE(Await(client_->JogStep({{'X', -5.0}})).ok);
  ASSERT_TRUE(client_->WaitIdle(5000).ok());
  EXPECT_NEAR(emulator_->Snapshot().machine_position[0], -5.0006, 1e-3);
}

// A long continuous jog into a limit ends inside it: the client adds up the increments as sent
// (4 decimals), not as computed. At 1000 mm/min each increment is 0.416667 mm, sent as 0.4167:
// over 48 increments the unrounded sum would fall 1.6 um behind the machine, and the last
// increment, clamped to the limit, would pass it (error:15: the jog stops with an error at the limit).
TEST_F(GrblIntegration, ContinuousJogIntoASoftLimitStopsInsideItWithoutARefusal) {
  StartEmulator(20.0);
  Connect();
  HomeMachine();
  ASSERT_NO_FATAL_FAILURE(MoveAndResyncX(*client_, -20.0));
  ASSERT_TRUE(client_->JogStart({{'X', 1.0}}, 1000.0).ok());
  const int64_t start = NowUs();
  bool at_limit = false;
  while (NowUs() - start < 10000000 && !at_limit) {
    client_->JogHeartbeat();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto e = emulator_->Snapshot();
    at_limit = e.state == MachineState::kIdle && e.machine_position[0] > -0.01;
  }
  const MachineSnapshot s = client_->Snapshot();
  std::string log;
  for (const auto& m : s.messages) log += "\n  " + m;
  ASSERT_TRUE(at_limit) << "the jog did not reach the limit: X " << emulator_->Snapshot().machine_position[0] << log;
  EXPECT_TRUE(s.jogging) << "the jog stopped by itself:" << log;
  EXPECT_FALSE(AnyMessageHas(s, "error:15")) << log;
  const double x = emulator_->Snapshot().machine_position[0];
  EXPECT_LE(x, 0.0);
  EXPECT_GE(x, -0.002);
  client_->JogStop();
  ASSERT_TRUE(client_->WaitIdle(5000).ok());
}

// A feed hold during a continuous jog is a jog cancel in GRBL; the client must end its jog too.
// It used to keep streaming increments while the operator's key (the heartbeat) stayed down, so
// the carriage ran on right after the hold (135 mm in the next second here).
TEST_F(GrblIntegration, FeedHoldDuringAContinuousJogStopsItForGood) {
  StartEmulator(5.0);
  Connect();
  HomeMachine();
  ASSERT_TRUE(Await(client_->MoveTo({{'X', -300.0}})).ok);
  ASSERT_TRUE(client_->WaitIdle(10000).ok());
  ASSERT_TRUE(WaitFor([&] { return client_->JogStart({{'X', -1.0}}).ok(); }, 5000));
  auto beat_for = [&](int64_t us) {
    const int64_t start = NowUs();
    while (NowUs() - start < us) {
      client_->JogHeartbeat();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  };
  beat_for(200000);
  ASSERT_LT(emulator_->Snapshot().machine_position[0], -301.0) << "the jog did not move";
  client_->FeedHold();
  const double at_hold = emulator_->Snapshot().machine_position[0];
  EXPECT_FALSE(client_->Snapshot().jogging);
  EXPECT_TRUE(AnyMessageHas(client_->Snapshot(), "jog stopped: feed hold"));
  // The key is still held, so the heartbeats go on (no WaitIdle here: without heartbeats the
  // dead-man would stop the jog and hide the bug): the machine comes to rest and stays there.
  const int64_t held = NowUs();
  bool at_rest = false;
  while (!at_rest && NowUs() - held < 2000000) {
    beat_for(20000);
    at_rest = !client_->Snapshot().jog_stopping && emulator_->Snapshot().state == MachineState::kIdle;
  }
  ASSERT_TRUE(at_rest) << emulator_->Snapshot().state_text;
  const double stopped_at = emulator_->Snapshot().machine_position[0];
  // Braking (3.5 mm at 2500 mm/min) plus the increments still in GRBL's RX buffer at the hold,
  // which run after it until the client's re-cancel (at most jog_queue_depth = 3 of 2.08 mm).
  EXPECT_GT(stopped_at, at_hold - 20.0) << "the jog ran on after the hold";
  beat_for(500000);
  std::string log;
  for (const auto& m : client_->Snapshot().messages) log += "\n  " + m;
  EXPECT_DOUBLE_EQ(emulator_->Snapshot().machine_position[0], stopped_at) << "the jog started again:" << log;
  EXPECT_EQ(emulator_->Snapshot().state, MachineState::kIdle);
  ASSERT_TRUE(client_->WaitIdle(5000).ok());
  client_->JogStop();  // the key comes up: nothing to stop
  // A new jog after the hold works as before.
  ASSERT_TRUE(WaitFor([&] { return client_->JogStart({{'X', 1.0}}).ok(); }, 5000));
  beat_for(100000);
  client_->JogStop();
  ASSERT_TRUE(client_->WaitIdle(5000).ok());
  EXPECT_GT(emulator_->Snapshot().machine_position[0], stopped_at);
}

TEST_F(GrblIntegration, StepJogIsClampedToTheSoftLimits) {
  StartEmulator(40.0);
  Connect();
  HomeMachine();
  // From X=-2, +100 would leave the travel [-1200, 0]: the client sends +1.999 instead (to
  // 1 um inside the limit: GrblClientOptions::jog_limit_margin).
  const CommandResult jog = Await(client_->JogStep({{'X', 100.0}}));
  ASSERT_TRUE(jog.ok) << jog.Describe();
  EXPECT_NE(jog.sent.find("X1.999F"), std::string::npos) << jog.sent;
  ASSERT_TRUE(client_->WaitIdle(5000).ok());
  EXPECT_NEAR(client_->Snapshot().mpos[0], 0.0, 1e-3);
  EXPECT_EQ(client_->Snapshot().state, MachineState::kIdle);  // no hard limit tripped
  const CommandResult again = Await(client_->JogStep({{'X', 10.0}}));
  EXPECT_FALSE(again.ok);
  EXPECT_EQ(again.failure.code, ErrorCode::kUnreachable);
}

TEST_F(GrblIntegration, RefusesSoftLimitViolationsBeforeSending) {
  StartEmulator(40.0);
  Connect();
  HomeMachine();
  const uint64_t received = emulator_->Snapshot().counters.lines_received;
  const CommandResult move = Await(client_->MoveTo({{'X', -1300.0}}));
  EXPECT_FALSE(move.ok);
  EXPECT_EQ(move.failure.code, ErrorCode::kUnreachable);
  EXPECT_NE(move.failure.message.find("soft limit"), std::string::npos) << move.failure.message;
  const CommandResult relative = Await(client_->Send("G91 G0 Z10"));
  EXPECT_FALSE(relative.ok);
  // A whole program is checked before its first line goes out.
  auto program = client_->StreamProgram({"G90 G1 X-100 F3000", "G1 X-200", "G1 Y-900", "G1 X-10"});
  ASSERT_FALSE(program.ok());
  EXPECT_NE(program.error().message.find("line 3"), std::string::npos) << program.error().message;
  // A line holding a real-time byte would be executed by GRBL as a command: refused.
  const CommandResult sneaky = Await(client_->Send("G1 X-10 F100 !"));
  EXPECT_FALSE(sneaky.ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(emulator_->Snapshot().counters.lines_received, received);  // nothing reached GRBL
}

TEST_F(GrblIntegration, FeedHoldAndResume) {
  StartEmulator(10.0);
  Connect();
  HomeMachine();
  const CommandResult move = Await(client_->MoveTo({{'X', -800.0}}, 3000.0));
  ASSERT_TRUE(move.ok);
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().state == MachineState::kRun; }, 2000));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  client_->FeedHold();
  ASSERT_TRUE(WaitFor([&] {
    const auto s = client_->Snapshot();
    return s.state == MachineState::kHold && s.substate == 0;
  }, 3000));
  const double held = client_->Snapshot().mpos[0];
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_NEAR(client_->Snapshot().mpos[0], held, 1e-6);
  EXPECT_GT(held, -800.0);
  client_->CycleStart();
  ASSERT_TRUE(client_->WaitIdle(20000).ok());
  EXPECT_NEAR(client_->Snapshot().mpos[0], -800.0, 1e-3);
}

TEST_F(GrblIntegration, RecoversFromAHardLimitAlarm) {
  StartEmulator(20.0);
  Connect();
  HomeMachine();
  ASSERT_TRUE(Await(client_->MoveTo({{'Y', -400.0}}, 3000.0)).ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  emulator_->TripLimit('Y', false);  // an obstacle presses the Y switch mid-move
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().alarm == 1; }, 2000));
  MachineSnapshot s = client_->Snapshot();
  EXPECT_TRUE(s.reset_required);
  EXPECT_FALSE(s.homed);
  EXPECT_NE(s.alarm_text.find("hard limit"), std::string::npos);
  EXPECT_FALSE(Await(client_->MoveTo({{'Y', -100.0}})).ok);
  emulator_->ReleaseLimits();
  client_->SoftReset();
  ASSERT_TRUE(WaitFor([&] { return !client_->Snapshot().reset_required; }, 3000));
  ASSERT_TRUE(client_->WaitReady(3000).ok());
  EXPECT_EQ(client_->Snapshot().state, MachineState::kAlarm);
  ASSERT_TRUE(Await(client_->Unlock()).ok);
  EXPECT_FALSE(Await(client_->MoveTo({{'Y', -100.0}})).ok);  // unlocked is not homed
  HomeMachine();
  const CommandResult moved = Await(client_->MoveTo({{'Y', -100.0}}, 3000.0));
  EXPECT_TRUE(moved.ok) << moved.Describe();
  EXPECT_TRUE(client_->WaitIdle(10000).ok());
}

TEST_F(GrblIntegration, UnplugMidProgramLosesAndRepeatsNothing) {
  StartEmulator(20.0);
  Connect();
  HomeMachine();
  // Spray pulses at 40 positions: move, valve on, dwell, valve off.
  std::vector<std::string> program = {"G21 G90"};
  int n = 1;
  for (int k = 0; k < 40; ++k) {
    char line[64];
    std::snprintf(line, sizeof(line), "N%d G1 X%.1f Y%.1f F6000", n++, -50.0 - 20.0 * k, -50.0 - 5.0 * (k % 3));
    program.push_back(line);
    std::snprintf(line, sizeof(line), "N%d M8", n++);
    program.push_back(line);
    std::snprintf(line, sizeof(line), "N%d G4 P0.2", n++);
    program.push_back(line);
    std::snprintf(line, sizeof(line), "N%d M9", n++);
    program.push_back(line);
  }
  auto id = client_->StreamProgram(program);
  ASSERT_TRUE(id.ok()) << id.error().ToString();
  // Pull the plug once about a third of the pulses ran.
  ASSERT_TRUE(WaitFor([&] {
    int on = 0;
    for (const auto& e : emulator_->Outputs()) on += e.output == "flood" && e.value == "on";
    return on >= 13;
  }, 30000));
  emulator_->Unplug(300);
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().link == LinkState::kLost; }, 3000));
  ProgramStatus status = *client_->GetProgram(*id);
  EXPECT_EQ(status.state, ProgramState::kInterrupted);
  ASSERT_GE(status.first_unanswered, 0);
  EXPECT_LE(status.suggested_resume, status.first_unanswered);
  // Lines answered before the unplug, lines sent without answer, lines never sent.
  size_t ok = 0, unconfirmed = 0, not_sent = 0;
  for (auto o : status.outcomes) {
    ok += o == LineOutcome::kOk;
    unconfirmed += o == LineOutcome::kUnconfirmed;
    not_sent += o == LineOutcome::kNotSent;
  }
  EXPECT_GT(ok, 0u);
  EXPECT_GT(not_sent, 0u);
  EXPECT_EQ(ok + unconfirmed + not_sent, program.size());
  // Reconnect: the emulator's new pty appears behind the same link after its delay.
  ASSERT_TRUE(WaitFor([&] {
    if (client_->Snapshot().link != LinkState::kReady) {
      (void)client_->Reconnect();
      client_->WaitReady(500).ok();
    }
    return client_->Snapshot().link == LinkState::kReady;
  }, 10000));
  EXPECT_FALSE(client_->Snapshot().homed);
  // No blind resume, and none before homing.
  EXPECT_FALSE(client_->ResumeProgram(*id, {}).ok());
  EXPECT_FALSE(client_->ResumeProgram(*id, {status.suggested_resume, true}).ok());
  HomeMachine();
  const Status resumed = client_->ResumeProgram(*id, {status.suggested_resume, true});
  ASSERT_TRUE(resumed.ok()) << resumed.error().ToString();
  ASSERT_TRUE(WaitFor([&] { return client_->GetProgram(*id)->state != ProgramState::kRunning; }, 60000));
  EXPECT_EQ(client_->GetProgram(*id)->state, ProgramState::kDone) << client_->GetProgram(*id)->message;
  ASSERT_TRUE(client_->WaitIdle(10000).ok());
  // Every spray pulse happened exactly once across both power-on sessions.
  std::vector<long> on_lines;
  for (const auto& e : emulator_->Outputs()) {
    if (e.output == "flood" && e.value == "on") on_lines.push_back(e.line_number);
  }
  std::set<long> unique(on_lines.begin(), on_lines.end());
  EXPECT_EQ(on_lines.size(), 40u);
  EXPECT_EQ(unique.size(), 40u);
  EXPECT_TRUE(std::is_sorted(on_lines.begin(), on_lines.end()));
  EXPECT_NEAR(client_->Snapshot().mpos[0], -50.0 - 20.0 * 39, 1e-3);
}

TEST_F(GrblIntegration, SurvivesGarbageAndADroppedOk) {
  StartEmulator(40.0);
  Connect();
  emulator_->SendGarbage();
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().garbage_lines > 0; }, 2000));
  EXPECT_EQ(client_->Snapshot().link, LinkState::kReady);
  const CommandResult gc = Await(client_->ReadParserState());
  EXPECT_TRUE(gc.ok) << gc.Describe();
  HomeMachine();
  emulator_->DropOks(1);
  const CommandResult dwell = Await(client_->Send("G4 P0.1"), 10000);
  EXPECT_TRUE(dwell.ok) << dwell.Describe();
  EXPECT_EQ(dwell.outcome, LineOutcome::kReplyLost);
  EXPECT_EQ(client_->Snapshot().lost_replies, 1u);
  EXPECT_TRUE(Await(client_->ReadParserState()).ok);  // and the stream is in step again
}

TEST_F(GrblIntegration, NoticesAStalledControllerAndItsReturn) {
  StartEmulator(40.0);
  Connect(/*response_timeout_ms=*/600);
  emulator_->Stall(1500);
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().link == LinkState::kUnresponsive; }, 3000));
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().link == LinkState::kReady; }, 5000));
  EXPECT_TRUE(Await(client_->ReadParserState()).ok);
}

TEST_F(GrblIntegration, CheckModeParsesAProgramWithoutMoving) {
  StartEmulator(40.0);
  Connect();
  HomeMachine();
  ASSERT_TRUE(Await(client_->SetCheckMode(true)).ok);
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().state == MachineState::kCheck; }, 2000));
  auto id = client_->StreamProgram({"G1 X-100 F3000", "G1 Y-100", "M8", "M9"});
  ASSERT_TRUE(id.ok()) << id.error().ToString();
  ASSERT_TRUE(WaitFor([&] { return client_->GetProgram(*id)->state == ProgramState::kDone; }, 5000));
  EXPECT_NEAR(emulator_->Snapshot().machine_position[0], -2.0, 1e-6);
  EXPECT_TRUE(emulator_->Outputs().empty());
  ASSERT_TRUE(Await(client_->SetCheckMode(false)).ok);
  ASSERT_TRUE(WaitFor([&] { return client_->Snapshot().state == MachineState::kIdle; }, 3000));
}

TEST_F(GrblIntegration, ArmSpraysAFlowerThroughThePlannedApproach) {
  auto rig = LoadRigProfile(testing::SourceDir() / "resources" / "rigs" / "pollinator.yaml");
  ASSERT_TRUE(rig.ok());
  StartEmulator(40.0, *rig->FindController("arm"));
  Connect();
  EXPECT_EQ(client_->Snapshot().rx_buffer_bytes, 1024);  // grblHAL's, from [OPT:]
  HomeMachine();
  auto arm = ArmKinematics::Create(rig->arm->arm);
  ASSERT_TRUE(arm.ok());
  const JointAngles current = JointsFromAxes(client_->Snapshot().mpos, *rig->arm);
  FlowerTarget flower;
  flower.pistil_mm = Eigen::Vector3d(-450.0, -150.0, 50.0);
  flower.growth_axis = Eigen::Vector3d(0.3, 0.2, 1.0).normalized();
  auto plan = PlanApproach(*arm, flower, {}, current, ApproachOptions::FromProfile(*rig->pollination));
  ASSERT_TRUE(plan.ok()) << plan.error().ToString();
  auto nozzle = EndEffector::Create(*rig->end_effector);
  ASSERT_TRUE(nozzle.ok());
  auto spray = nozzle->ActionLines("spray_pulse");
  ASSERT_TRUE(spray.ok());
  auto program = ApproachProgram(*plan, *rig->arm, *rig->FindController("arm"), *spray, 3600.0);
  ASSERT_TRUE(program.ok()) << program.error().ToString();
  auto id = client_->StreamProgram(*program);
  ASSERT_TRUE(id.ok()) << id.error().ToString();
  ASSERT_TRUE(WaitFor([&] { return client_->GetProgram(*id)->state != ProgramState::kRunning; }, 60000));
  ASSERT_EQ(client_->GetProgram(*id)->state, ProgramState::kDone) << client_->GetProgram(*id)->message;
  ASSERT_TRUE(client_->WaitIdle(10000).ok());
  // One pollen puff of the profile's 0.25 s, with the nozzle at the spray pose.
  const auto outputs = emulator_->Outputs();
  ASSERT_EQ(outputs.size(), 2u);
  EXPECT_EQ(outputs[0].output, "flood");
  EXPECT_EQ(outputs[0].value, "on");
  EXPECT_EQ(outputs[1].value, "off");
  EXPECT_NEAR(outputs[1].time_s - outputs[0].time_s, 0.25, 0.01);
  // Back at the approach start after the retreat.
  const JointAngles final_joints = JointsFromAxes(client_->Snapshot().mpos, *rig->arm);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(final_joints[i], plan->approach.front()[i], 1e-4);
}

TEST(GrblSerialPort, MissingPortIsAClearError) {
  auto port = OpenSerialPort("/dev/does-not-exist-anthesis");
  ASSERT_FALSE(port.ok());
  EXPECT_EQ(port.error().code, ErrorCode::kNotFound);
  auto not_tty = OpenSerialPort("/dev/null");
  ASSERT_FALSE(not_tty.ok());
  EXPECT_NE(not_tty.error().message.find("not a serial device"), std::string::npos);
}

TEST(GrblSerialPort, ExclusiveOpenKeepsASecondProgramOut) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores TIOCEXCL; run as a normal user to check exclusivity";
  auto pty = sim::PseudoTerminal::Open();
  ASSERT_TRUE(pty.ok());
  auto first = OpenSerialPort((*pty)->slave_path());
  ASSERT_TRUE(first.ok()) << first.error().ToString();
  auto second = OpenSerialPort((*pty)->slave_path());
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().message.find("busy"), std::string::npos) << second.error().message;
}

TEST(GrblSerialPort, NonStandardBaudRateOnAPty) {
  auto pty = sim::PseudoTerminal::Open();
  ASSERT_TRUE(pty.ok());
  SerialOptions options;
  options.baud = 250000;  // not in termios' list: set through termios2/BOTHER
  auto port = OpenSerialPort((*pty)->slave_path(), options);
  ASSERT_TRUE(port.ok()) << port.error().ToString();
  EXPECT_NE((*port)->Describe().find("250000"), std::string::npos);
}

}  // namespace
}  // namespace anthesis::robot
