// End-to-end: `anthesis sim` in the background, `anthesis gantry|arm` talking to it over the pty,
// as a user runs them. Every wait is bounded; the simulator is stopped with SIGTERM.
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/test_data.h"

namespace anthesis::testing {
namespace {

namespace fs = std::filesystem;

// `anthesis sim KIND --pty-link DIR/KIND.pty --control DIR/KIND.ctl --time-scale 50` as a child.
class SimProcess {
 public:
  SimProcess(const std::string& kind, const fs::path& dir, double time_scale = 50.0) {
    link_ = dir / (kind + ".pty");
    control_ = dir / (kind + ".ctl");
    log_ = dir / (kind + ".log");
    const std::string binary = AnthesisBinary().string();
    const std::string scale = std::to_string(time_scale);
    pid_ = ::fork();
    if (pid_ == 0) {
      std::FILE* out = std::freopen(log_.c_str(), "w", stdout);
      (void)out;
      ::execl(binary.c_str(), "anthesis", "sim", kind.c_str(), "--pty-link", link_.c_str(), "--control",
              control_.c_str(), "--time-scale", scale.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    for (int i = 0; i < 250 && !(fs::exists(link_) && fs::exists(control_)); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  ~SimProcess() { Stop(); }

  // SIGTERM and wait (at most 5 s, then SIGKILL); returns the exit code.
  int Stop() {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    int status = 0;
    for (int i = 0; i < 250; ++i) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        return exit_code_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return -1;
  }

  // One control-channel command, its one-line reply.
  std::string Control(const std::string& command) const {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, control_.c_str(), sizeof(addr.sun_path) - 1);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
      ::close(fd);
      return "connect failed";
    }
    const std::string line = command + "\n";
    if (::write(fd, line.data(), line.size()) < 0) return "write failed";
    timeval tv{2, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    std::string reply;
    char buffer[4096];
    while (reply.find('\n') == std::string::npos) {
      const ssize_t n = ::read(fd, buffer, sizeof(buffer));
      if (n <= 0) break;
      reply.append(buffer, static_cast<size_t>(n));
    }
    ::close(fd);
    return reply;
  }

  const fs::path& link() const { return link_; }
  const fs::path& log() const { return log_; }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  fs::path link_, control_, log_;
};

std::string Anthesis(const std::string& args) { return AnthesisBinary().string() + " " + args; }

nlohmann::json JsonOf(const CommandResult& r) {
  try {
    return nlohmann::json::parse(r.output);
  } catch (const std::exception&) {
    ADD_FAILURE() << "not JSON: " << r.output;
    return {};
  }
}

TEST(CliRig, SimPrintsItsPtyAndStopsCleanlyOnSigterm) {
  const fs::path dir = MakeTempDir("cli-sim");
  SimProcess sim("gantry", dir);
  ASSERT_TRUE(fs::exists(sim.link()));
  EXPECT_TRUE(fs::is_symlink(sim.link()));
  EXPECT_EQ(sim.Stop(), 0);
  EXPECT_FALSE(fs::exists(sim.link()));  // the link goes with the simulator
  std::ifstream log(sim.log());
  std::string first;
  std::getline(log, first);
  EXPECT_EQ(first, "pty " + sim.link().string());
  fs::remove_all(dir);
}

TEST(CliRig, GantryStatusHomeMoveAndLimits) {
  const fs::path dir = MakeTempDir("cli-gantry");
  SimProcess sim("gantry", dir);
  const std::string port = "--port " + sim.link().string();
  // A fresh controller: locked in alarm, nothing learnt yet.
  CommandResult status = RunCommand(Anthesis("gantry " + port + " status --json"));
  ASSERT_EQ(status.exit_code, 0) << status.output;
  nlohmann::json j = JsonOf(status);
  EXPECT_EQ(j["state"], "Alarm");
  EXPECT_EQ(j["link"], "ready");
  EXPECT_EQ(j["firmware"], "Grbl 1.1h");
  // Motion before homing is refused.
  CommandResult early = RunCommand(Anthesis("gantry " + port + " --rig harvester move X-100"), true);
  EXPECT_EQ(early.exit_code, 1) << early.output;
  EXPECT_NE(early.output.find("alarm"), std::string::npos) << early.output;
  CommandResult home = RunCommand(Anthesis("gantry " + port + " --rig harvester home"));
  ASSERT_EQ(home.exit_code, 0) << home.output;
  EXPECT_NE(home.output.find("X=-2.000"), std::string::npos) << home.output;
  // The simulated board does not reset when the port opens: the operator vouches for the homing.
  CommandResult move = RunCommand(Anthesis("gantry " + port + " --rig harvester --trust-position move X-100 Y-50 "
                                           "--feed 4000 --json"));
  ASSERT_EQ(move.exit_code, 0) << move.output;
  j = JsonOf(move);
  EXPECT_NEAR(j["mpos"]["X"].get<double>(), -100.0, 1e-3);
  EXPECT_NEAR(j["mpos"]["Y"].get<double>(), -50.0, 1e-3);
  CommandResult jog = RunCommand(Anthesis("gantry " + port + " --rig harvester --trust-position jog Z5 --json"));
  ASSERT_EQ(jog.exit_code, 0) << jog.output;
  EXPECT_NEAR(JsonOf(jog)["mpos"]["Z"].get<double>(), 0.0, 1e-3);  // clamped at the travel end
  CommandResult beyond = RunCommand(Anthesis("gantry " + port + " --rig harvester --trust-position move X-1300"), true);
  EXPECT_EQ(beyond.exit_code, 2) << beyond.output;
  EXPECT_NE(beyond.output.find("soft limit"), std::string::npos) << beyond.output;
  CommandResult settings = RunCommand(Anthesis("gantry " + port + " settings --set 110=4500"));
  ASSERT_EQ(settings.exit_code, 0) << settings.output;
  EXPECT_NE(settings.output.find("$110=4500.000"), std::string::npos) << settings.output;
  EXPECT_NE(settings.output.find("max rate"), std::string::npos);
  EXPECT_EQ(sim.Stop(), 0);
  fs::remove_all(dir);
}

TEST(CliRig, AlarmsAreReportedAndResetRecovers) {
  const fs::path dir = MakeTempDir("cli-alarm");
  SimProcess sim("gantry", dir);
  const std::string port = "--port " + sim.link().string();
  ASSERT_EQ(RunCommand(Anthesis("gantry " + port + " --rig harvester home")).exit_code, 0);
  EXPECT_EQ(sim.Control("limit X+"), "ok\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(sim.Control("release"), "ok\n");
  CommandResult status = RunCommand(Anthesis("gantry " + port + " status --json"));
  ASSERT_EQ(status.exit_code, 0) << status.output;
  EXPECT_EQ(JsonOf(status)["state"], "Alarm");
  CommandResult move = RunCommand(Anthesis("gantry " + port + " --rig harvester --trust-position move X-10"), true);
  EXPECT_EQ(move.exit_code, 1) << move.output;
  CommandResult unlock = RunCommand(Anthesis("gantry " + port + " unlock"));
  EXPECT_EQ(unlock.exit_code, 0) << unlock.output;
  EXPECT_NE(unlock.output.find("not trusted"), std::string::npos);
  EXPECT_EQ(sim.Stop(), 0);
  fs::remove_all(dir);
}

TEST(CliRig, ClearErrorsForMissingPortsAndSilentDevices) {
  CommandResult missing = RunCommand(Anthesis("gantry status"), true);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("missing --port"), std::string::npos) << missing.output;
  CommandResult absent = RunCommand(Anthesis("gantry --port /dev/no-such-port status"), true);
  EXPECT_EQ(absent.exit_code, 2);
  EXPECT_NE(absent.output.find("no such serial port"), std::string::npos) << absent.output;
  CommandResult not_tty = RunCommand(Anthesis("gantry --port /dev/null status"), true);
  EXPECT_EQ(not_tty.exit_code, 2);
  EXPECT_NE(not_tty.output.find("not a serial device"), std::string::npos) << not_tty.output;
  CommandResult action = RunCommand(Anthesis("gantry --port /dev/null dance"), true);
  EXPECT_EQ(action.exit_code, 2);
  // A controller that never answers (stalled): a one-line timeout, exit 1.
  const fs::path dir = MakeTempDir("cli-stall");
  SimProcess sim("gantry", dir);
  EXPECT_EQ(sim.Control("stall 20000"), "ok\n");
  CommandResult silent = RunCommand(Anthesis("gantry --port " + sim.link().string() + " status"), true);
  EXPECT_EQ(silent.exit_code, 1) << silent.output;
  EXPECT_NE(silent.output.find("no answer"), std::string::npos) << silent.output;
  EXPECT_EQ(std::count(silent.output.begin(), silent.output.end(), '\n'), 1);  // one line
  sim.Stop();
  fs::remove_all(dir);
}

TEST(CliRig, ArmPoseThroughTheInverseKinematics) {
  CommandResult dry = RunCommand(Anthesis("arm pose -450 -150 200 180 0 0 --dry-run --json"));
  ASSERT_EQ(dry.exit_code, 0) << dry.output;
  nlohmann::json j = JsonOf(dry);
  ASSERT_EQ(j["joints_deg"].size(), 6u);
  EXPECT_LT(j["position_error_mm"].get<double>(), 0.01);
  CommandResult far = RunCommand(Anthesis("arm pose 3000 0 0 0 0 0 --dry-run"), true);
  EXPECT_EQ(far.exit_code, 2) << far.output;
  EXPECT_NE(far.output.find("reach"), std::string::npos) << far.output;

  const fs::path dir = MakeTempDir("cli-arm");
  SimProcess sim("arm", dir);
  const std::string port = "--port " + sim.link().string();
  CommandResult home = RunCommand(Anthesis("arm " + port + " home"));
  ASSERT_EQ(home.exit_code, 0) << home.output;
  CommandResult pose = RunCommand(Anthesis("arm " + port + " --trust-position --feed 3600 pose -450 -150 200 180 0 0"));
  ASSERT_EQ(pose.exit_code, 0) << pose.output;
  CommandResult status = RunCommand(Anthesis("arm " + port + " status --json"));
  ASSERT_EQ(status.exit_code, 0) << status.output;
  j = JsonOf(status);
  EXPECT_EQ(j["units"], "deg");
  EXPECT_NEAR(j["tool_in_base"]["x_mm"].get<double>(), -450.0, 0.01);
  EXPECT_NEAR(j["tool_in_base"]["y_mm"].get<double>(), -150.0, 0.01);
  EXPECT_NEAR(j["tool_in_base"]["z_mm"].get<double>(), 200.0, 0.01);
  CommandResult joints = RunCommand(Anthesis("arm " + port + " --trust-position move 0 -90 90 -90 -90 0 --json"));
  ASSERT_EQ(joints.exit_code, 0) << joints.output;
  EXPECT_NEAR(JsonOf(joints)["joints_deg"][1].get<double>(), -90.0, 1e-3);
  EXPECT_EQ(sim.Stop(), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace anthesis::testing
