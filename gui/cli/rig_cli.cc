#include "gui/cli/rig_cli.h"

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "gui/cli/cli_common.h"
#include "robot/grbl_protocol.h"

namespace anthesis::cli {

using robot::CommandFuture;
using robot::CommandResult;
using robot::ControllerProfile;
using robot::ControllerRole;
using robot::GrblClient;
using robot::GrblClientOptions;
using robot::LinkState;
using robot::MachineSnapshot;

namespace {

constexpr int kConnectTimeoutMs = 6000;

const char* SettingMeaning(int id) {
  switch (id) {
    case 0: return "step pulse, us";
    case 1: return "step idle delay, ms";
    case 2: return "step port invert, mask";
    case 3: return "direction port invert, mask";
    case 4: return "step enable invert, boolean";
    case 5: return "limit pins invert, boolean";
    case 6: return "probe pin invert, boolean";
    case 10: return "status report, mask (1 MPos, 2 buffer)";
    case 11: return "junction deviation, mm";
    case 12: return "arc tolerance, mm";
    case 13: return "report inches, boolean";
    case 20: return "soft limits, boolean";
    case 21: return "hard limits, boolean";
    case 22: return "homing cycle, boolean";
    case 23: return "homing direction invert, mask";
    case 24: return "homing feed, units/min";
    case 25: return "homing seek, units/min";
    case 26: return "homing debounce, ms";
    case 27: return "homing pull-off, units";
    case 30: return "max spindle speed, rpm";
    case 31: return "min spindle speed, rpm";
    case 32: return "laser mode, boolean";
    default: break;
  }
  if (id >= 100 && id < 110) return "steps per unit";
  if (id >= 110 && id < 120) return "max rate, units/min";
  if (id >= 120 && id < 130) return "acceleration, units/s^2";
  if (id >= 130 && id < 140) return "max travel, units";
  return "";
}

// Axes and limits from a `$$` dump, with GRBL's convention of travel over [-max travel, 0].
ControllerProfile ControllerFromSettings(const robot::GrblSettings& settings, ControllerRole role, int axes) {
  ControllerProfile c;
  c.name = robot::ControllerRoleName(role);
  c.role = role;
  auto value = [&](int id, double fallback) {
    const auto it = settings.find(id);
    return it == settings.end() ? fallback : std::strtod(it->second.c_str(), nullptr);
  };
  c.soft_limits = value(20, 0.0) != 0.0;
  c.homing.enabled = value(22, 0.0) != 0.0;
  c.homing.required = c.homing.enabled;
  for (int i = 0; i < axes; ++i) {
    if (settings.count(130 + i) == 0) break;
    robot::AxisProfile a;
    a.letter = robot::kGrblAxisOrder[i];
    a.units = role == ControllerRole::kArm ? robot::AxisUnits::kDegrees : robot::AxisUnits::kMillimetres;
    a.min = -value(130 + i, 0.0);
    a.max = 0.0;
    a.max_rate = value(110 + i, 1000.0);
    a.acceleration = value(120 + i, 100.0);
    c.axes.push_back(a);
  }
  c.jog.max_rate = 1000.0;
  for (const auto& a : c.axes) c.jog.max_rate = std::min(c.jog.max_rate, a.max_rate);
  return c;
}

std::string StateName(const MachineSnapshot& s) { return robot::grbl::MachineStateName(s.state); }

std::string AxisList(const ControllerProfile& c) {
  std::string s;
  for (const auto& a : c.axes) s += a.letter;
  return s;
}

}  // namespace

void AddMachineOptions(CLI::App* cmd, MachineCommandOptions& o, const std::string& actions_help) {
  cmd->add_option("--port", o.port, "Serial device or pty of the controller (e.g. /dev/ttyUSB0)");
  cmd->add_option("--baud", o.baud, "Baud rate (default: the profile's, or 115200)");
  cmd->add_option("--rig", o.rig, "Rig profile: pollinator, harvester or a YAML path (soft limits, axes)");
  cmd->add_option("--controller", o.controller, "Controller name in the rig profile (default: by role)");
  cmd->add_flag("--json", o.json, "Print the result as JSON (docs/json/gantry.md)");
  cmd->add_option("--timeout", o.timeout_s, "Longest wait for the action, seconds (default: from the move)");
  cmd->add_option("--feed", o.feed, "Feed rate, units/min (moves: default rapid; jogs: the jog rate)");
  cmd->add_flag("--trust-position", o.trust_position,
                "The machine was homed earlier and kept power: allow motion without homing again");
  cmd->add_flag("--home-first", o.home_first, "Run the homing cycle before the action");
  cmd->add_option("--set", o.set, "settings: write ID=VALUE (repeatable), then print");
  cmd->add_option("action", o.action, actions_help)->required();
  cmd->add_option("words", o.words, "Axis words (X10 Y-5) or values for the action");
}

MachineConnection ConnectMachine(const std::string& command, const MachineCommandOptions& o, ControllerRole role) {
  MachineConnection c;
  if (o.port.empty()) {
    Fail(command, MakeError(ErrorCode::kInvalidArgument,
                            "missing --port (a serial device, or the pty that `anthesis sim` printed)"));
  }
  std::string rig_name = o.rig;
  if (rig_name.empty() && role == ControllerRole::kArm) rig_name = "pollinator";  // the arm needs its DH table
  if (!rig_name.empty()) {
    c.rig = OrFail(command, robot::LoadRigProfile(robot::RigProfilePath(rig_name)));
    const ControllerProfile* found = nullptr;
    for (const auto& controller : c.rig->controllers) {
      if (!o.controller.empty() ? controller.name == o.controller : controller.role == role) found = &controller;
    }
    if (found == nullptr) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument,
                              "rig '" + c.rig->name + "' has no " +
                                  (o.controller.empty() ? std::string(robot::ControllerRoleName(role)) + " controller"
                                                        : "controller '" + o.controller + "'")));
    }
    c.controller = *found;
  } else {
    c.controller.name = robot::ControllerRoleName(role);
    c.controller.role = role;
  }
  GrblClientOptions options = rig_name.empty() ? GrblClientOptions{} : GrblClientOptions::FromProfile(c.controller);
  options.port = o.port;
  if (o.baud > 0) options.baud = o.baud;
  if (rig_name.empty()) {
    options.soft_limits = false;  // learnt from $$ below
    options.require_homing = true;
  }
  options.connect_timeout_ms = kConnectTimeoutMs;
  c.client = OrFail(command, GrblClient::Open(options));
  const Status ready = c.client->WaitReady(kConnectTimeoutMs + 1000);
  if (!ready.ok()) Fail(command, MakeError(ErrorCode::kIoError, ready.error().message));
  if (rig_name.empty()) {
    const CommandResult settings = AwaitOrFail(command, c.client->ReadSettings(), 5000);
    auto parsed = robot::ParseSettings(settings);
    if (!parsed.ok()) Fail(command, MakeError(ErrorCode::kIoError, parsed.error().message));
    c.controller = ControllerFromSettings(*parsed, role, role == ControllerRole::kArm ? 6 : 3);
    c.controller.port = o.port;
    c.client->SetAxes(c.controller.axes, c.controller.soft_limits);
  }
  return c;
}

std::map<char, double> ParseAxisWords(const std::string& command, const std::vector<std::string>& words,
                                      const ControllerProfile& controller) {
  std::map<char, double> out;
  for (const std::string& w : words) {
    if (w.size() < 2) Fail(command, MakeError(ErrorCode::kInvalidArgument, "bad axis word '" + w + "' (e.g. X10)"));
    const char letter = static_cast<char>(std::toupper(static_cast<unsigned char>(w[0])));
    if (controller.FindAxis(letter) == nullptr) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, std::string("no axis ") + letter +
                                                               " on this controller (axes " + AxisList(controller) + ")"));
    }
    char* end = nullptr;
    const double v = std::strtod(w.c_str() + 1, &end);
    if (*end != '\0' || !std::isfinite(v)) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, "bad number in axis word '" + w + "'"));
    }
    if (out.count(letter)) Fail(command, MakeError(ErrorCode::kInvalidArgument, std::string("axis ") + letter + " given twice"));
    out[letter] = v;
  }
  if (out.empty()) Fail(command, MakeError(ErrorCode::kInvalidArgument, "no axis words given (e.g. X10 Y-5)"));
  return out;
}

CommandResult AwaitOrFail(const std::string& command, const CommandFuture& future, int timeout_ms) {
  if (future.wait_for(std::chrono::milliseconds(timeout_ms)) != std::future_status::ready) {
    Fail(command, MakeError(ErrorCode::kTimeout, "no answer from the controller within " +
                                                     std::to_string(timeout_ms / 1000) + " s"));
  }
  const CommandResult r = future.get();
  if (r.ok) return r;
  if (r.error_code != 0) {
    Fail(command, MakeError(ErrorCode::kFailedPrecondition, "controller answered error:" + std::to_string(r.error_code) +
                                                                " (" + r.error_text + ") to '" + r.sent + "'"));
  }
  // A target outside the soft limits is bad input, like any other wrong argument.
  if (r.failure.code == ErrorCode::kUnreachable) Fail(command, MakeError(ErrorCode::kInvalidArgument, r.failure.message));
  Fail(command, r.failure);
}

void WaitIdleOrFail(const std::string& command, GrblClient& client, int timeout_ms) {
  const Status idle = client.WaitIdle(timeout_ms);
  const MachineSnapshot s = client.Snapshot();
  if (s.alarm != 0) {
    Fail(command, MakeError(ErrorCode::kFailedPrecondition,
                            "ALARM:" + std::to_string(s.alarm) + " (" + s.alarm_text + ")"));
  }
  if (!idle.ok()) Fail(command, MakeError(idle.error().code, idle.error().message));
}

int MoveTimeoutMs(const MachineCommandOptions& o, const ControllerProfile& controller, double distance, double feed) {
  if (o.timeout_s > 0) return static_cast<int>(o.timeout_s * 1000);
  double rate = feed;
  if (!(rate > 0)) {
    rate = 1e300;
    for (const auto& a : controller.axes) rate = std::min(rate, a.max_rate);
    if (!(rate < 1e299)) rate = 500.0;
  }
  return static_cast<int>((distance / rate * 60.0 * 1.5 + 10.0) * 1000.0);
}

void PrepareForMotion(const std::string& command, const MachineCommandOptions& o, MachineConnection& c) {
  if (o.home_first) {
    const int timeout = o.timeout_s > 0 ? static_cast<int>(o.timeout_s * 1000)
                                        : static_cast<int>(c.controller.homing.timeout_s * 1000);
    AwaitOrFail(command, c.client->Home(), timeout);
    WaitIdleOrFail(command, *c.client, 10000);
  } else if (o.trust_position) {
    c.client->TrustPosition();
  }
  if (c.controller.axes.empty() || (!c.controller.soft_limits && !c.rig)) {
    Fail(command, MakeError(ErrorCode::kFailedPrecondition,
                            "no soft limits known (controller's $20=0 and no --rig): refusing to move"));
  }
}

bool RunCommonAction(const std::string& command, const MachineCommandOptions& o, MachineConnection& c) {
  GrblClient& client = *c.client;
  if (o.action == "home") {
    const int timeout = o.timeout_s > 0 ? static_cast<int>(o.timeout_s * 1000)
                                        : static_cast<int>(c.controller.homing.timeout_s * 1000);
    AwaitOrFail(command, client.Home(), timeout);
    WaitIdleOrFail(command, client, 10000);
    if (o.json) {
      std::cout << SnapshotJson(client.Snapshot(), c.controller).dump(2) << '\n';
    } else {
      std::cout << "homed\n";
      PrintSnapshot(client.Snapshot(), c.controller);
    }
    return true;
  }
  if (o.action == "unlock") {
    AwaitOrFail(command, client.Unlock(), 5000);
    std::cout << "unlocked: the position is not trusted; home before moving\n";
    return true;
  }
  if (o.action == "reset") {
    client.SoftReset();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const Status ready = client.WaitReady(5000);
    if (!ready.ok()) Fail(command, MakeError(ErrorCode::kTimeout, "no banner after the reset: " + ready.error().message));
    std::cout << "reset\n";
    PrintSnapshot(client.Snapshot(), c.controller);
    return true;
  }
  if (o.action == "settings") {
    for (const std::string& assignment : o.set) {
      const size_t eq = assignment.find('=');
      char* end = nullptr;
      const long id = eq == std::string::npos ? -1 : std::strtol(assignment.c_str(), &end, 10);
      const double value = eq == std::string::npos ? NAN : std::strtod(assignment.c_str() + eq + 1, nullptr);
      if (id < 0 || end != assignment.c_str() + eq || !std::isfinite(value)) {
        Fail(command, MakeError(ErrorCode::kInvalidArgument, "bad --set '" + assignment + "' (expected ID=VALUE, e.g. 110=3000)"));
      }
      AwaitOrFail(command, client.WriteSetting(static_cast<int>(id), value), 5000);
    }
    const CommandResult r = AwaitOrFail(command, client.ReadSettings(), 5000);
    auto settings = OrFail(command, robot::ParseSettings(r));
    if (o.json) {
      nlohmann::json j = nlohmann::json::object();
      for (const auto& [id, value] : settings) j[std::to_string(id)] = value;
      std::cout << j.dump(2) << '\n';
    } else {
      for (const auto& [id, value] : settings) {
        std::string line = "$" + std::to_string(id) + "=" + value;
        line.resize(std::max<size_t>(line.size(), 16), ' ');
        std::cout << line << "  " << SettingMeaning(id) << '\n';
      }
    }
    return true;
  }
  return false;
}

nlohmann::json SnapshotJson(const MachineSnapshot& s, const ControllerProfile& controller) {
  auto axes = [&](const std::vector<double>& v) {
    nlohmann::json j = nlohmann::json::object();
    for (size_t i = 0; i < v.size() && i < 9; ++i) j[std::string(1, robot::kGrblAxisOrder[i])] = v[i];
    return j;
  };
  nlohmann::json j = {
      {"link", robot::LinkStateName(s.link)},
      {"firmware", s.firmware},
      {"state", StateName(s)},
      {"substate", s.substate},
      {"mpos", axes(s.mpos)},
      {"wpos", axes(s.wpos)},
      {"wco", axes(s.wco)},
      {"feed", s.feed ? nlohmann::json(*s.feed) : nlohmann::json(nullptr)},
      {"spindle", s.spindle ? nlohmann::json(*s.spindle) : nlohmann::json(nullptr)},
      {"pins", s.pins},
      {"overrides", {s.overrides[0], s.overrides[1], s.overrides[2]}},
      {"accessories", s.accessories},
      {"homed", s.homed},
      {"rx_buffer_bytes", s.rx_buffer_bytes},
  };
  j["alarm"] = s.alarm != 0 ? nlohmann::json{{"code", s.alarm}, {"text", s.alarm_text}} : nlohmann::json(nullptr);
  j["reset_required"] = s.reset_required;
  j["units"] = controller.role == ControllerRole::kArm ? "deg" : "mm";
  return j;
}

void PrintSnapshot(const MachineSnapshot& s, const ControllerProfile& controller) {
  auto axes = [&](const std::vector<double>& v) {
    std::string out;
    for (size_t i = 0; i < v.size() && i < 9; ++i) {
      char buffer[48];
      std::snprintf(buffer, sizeof(buffer), "%s%c=%.3f", out.empty() ? "" : " ", robot::kGrblAxisOrder[i], v[i]);
      out += buffer;
    }
    return out.empty() ? std::string("-") : out;
  };
  std::cout << "firmware  " << s.firmware << '\n'
            << "state     " << (s.state_text.empty() ? StateName(s) : s.state_text) << '\n'
            << "mpos      " << axes(s.mpos) << (controller.role == ControllerRole::kArm ? " deg" : " mm") << '\n'
            << "wpos      " << axes(s.wpos) << '\n';
  if (s.feed) std::cout << "feed      " << *s.feed << '\n';
  std::cout << "pins      " << (s.pins.empty() ? "-" : s.pins) << '\n'
            << "homed     " << (s.homed ? "yes" : "no") << '\n';
  if (s.alarm != 0) std::cout << "alarm     ALARM:" << s.alarm << " " << s.alarm_text << '\n';
  if (s.reset_required) std::cout << "          reset required (anthesis ... reset)\n";
}

}  // namespace anthesis::cli
