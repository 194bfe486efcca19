// Shared by `anthesis gantry` and `anthesis arm`: options, connecting to the controller with
// clear one-line errors (missing port, no banner, timeouts, alarms), axis words ("X10"),
// waiting for motion to finish, and the status printout.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "robot/grbl_client.h"
#include "robot/rig_profile.h"

namespace anthesis::cli {

struct MachineCommandOptions {
  std::string port;
  int baud = 0;                  // 0: the profile's (or 115200)
  std::string rig;               // profile name or path; empty: none (gantry) / pollinator (arm)
  std::string controller;        // controller name in the profile (default: by role)
  bool json = false;
  double timeout_s = 0.0;        // 0: worked out from the move
  double feed = 0.0;             // units/min; 0: rapid for moves, the jog rate for jogs
  bool trust_position = false;   // the machine was homed earlier and kept power
  bool home_first = false;
  bool dry_run = false;          // arm pose: solve only
  std::vector<std::string> set;  // settings: "110=3000"
  std::string action;
  std::vector<std::string> words;
};

// Adds --port, --baud, --rig, ... and the action/words positionals to a machine command.
void AddMachineOptions(CLI::App* cmd, MachineCommandOptions& o, const std::string& actions_help);

struct MachineConnection {
  std::optional<robot::RigProfile> rig;
  robot::ControllerProfile controller;  // from the rig, or learnt from $$
  std::unique_ptr<robot::GrblClient> client;
};

// Loads the profile (if any), opens the port and waits for the controller; fails the command.
MachineConnection ConnectMachine(const std::string& command, const MachineCommandOptions& o,
                                 robot::ControllerRole role);

// "X10" "Y-2.5" -> {X: 10, Y: -2.5}; fails on anything else.
std::map<char, double> ParseAxisWords(const std::string& command, const std::vector<std::string>& words,
                                      const robot::ControllerProfile& controller);

// Waits for a command's answer; fails the command on refusals, errors, timeouts, alarms.
robot::CommandResult AwaitOrFail(const std::string& command, const robot::CommandFuture& future, int timeout_ms);
// Waits until the machine is idle after motion; fails on alarms and timeouts.
void WaitIdleOrFail(const std::string& command, robot::GrblClient& client, int timeout_ms);

// Runs the actions both commands share (status handled by the caller): home, unlock, reset,
// settings. Returns false when the action is not one of them.
bool RunCommonAction(const std::string& command, const MachineCommandOptions& o, MachineConnection& c);

// The machine snapshot as JSON (docs/json/gantry.md) and as text lines.
nlohmann::json SnapshotJson(const robot::MachineSnapshot& s, const robot::ControllerProfile& controller);
void PrintSnapshot(const robot::MachineSnapshot& s, const robot::ControllerProfile& controller);

// Homes (when --home-first) or trusts the position (when --trust-position) before motion.
void PrepareForMotion(const std::string& command, const MachineCommandOptions& o, MachineConnection& c);

// Longest wait for a move of `distance` units at `feed` units/min (or the controller's slowest
// max rate for rapids), with margin for acceleration.
int MoveTimeoutMs(const MachineCommandOptions& o, const robot::ControllerProfile& controller, double distance,
                  double feed);

}  // namespace anthesis::cli
