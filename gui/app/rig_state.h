// The rig as the panels see it: the loaded profile, each controller's connection and live
// status (from the GRBL client's snapshots), and where the machine is.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "robot/rig_profile.h"

namespace anthesis::gui {

struct AxisView {
  char letter = 'X';
  std::string units;  // "mm" or "deg"
  double min = 0.0;   // soft limits, machine coordinates
  double max = 0.0;
  double position = 0.0;  // machine position (MPos), axis units
  double work_position = 0.0;  // WPos
};

struct ControllerView {
  std::string name;  // "gantry", "arm"
  std::string role;
  std::string port;  // device path, or the emulator's pty on the simulated rig
  bool simulated = false;
  std::vector<AxisView> axes;

  // Live, from the client (when connected).
  bool connected = false;
  bool connecting = false;
  std::string state = "Disconnected";  // GRBL state: Idle, Run, Hold, Jog, Alarm, Door, Check, Home, Sleep
  std::string version;                 // from the banner
  bool homed = false;
  bool position_trusted = false;       // homed, or vouched for by the operator
  bool settling = false;               // motion refused until the next status report (after a stop, reset, homing)
  bool reset_required = false;         // a limit alarm waits for a soft reset
  int alarm_code = 0;                  // 0: none
  std::string alarm_text;              // what the alarm means
  std::string alarm_remedy;            // the way out (unlock, home, reset...)
  std::string last_error;              // the last error:N or driver error, with its text
  double feed = 0.0;                   // FS: current feed (units/min) and spindle
  double spindle = 0.0;
  std::string limit_pins;              // Pn: e.g. "X" when the X limit is tripped
  int planner_free = -1;               // Bf: planner blocks free (-1 unknown)
  int rx_free = -1;                    // Bf: RX bytes free
  bool jogging = false;
  uint64_t status_count = 0;           // status reports received
  std::vector<std::string> messages;   // the controller's recent messages, newest last
};

struct RigState {
  std::shared_ptr<const robot::RigProfile> profile;
  std::string name;
  std::string description;
  std::string source;     // profile file
  bool simulated = true;  // every controller on the built-in emulator
  std::vector<ControllerView> controllers;
  std::array<double, 6> arm_joints_deg{};  // current joints (from the arm controller)
  bool stopped = false;                    // STOP was pressed and not yet cleared
  std::vector<std::string> ports;          // serial ports to offer (emulator ptys first)

  ControllerView* Find(const std::string& name);
  const ControllerView* Find(const std::string& name) const;
  nlohmann::json ToJson() const;
};

// The controllers' views for a freshly loaded profile (disconnected, at home positions).
RigState MakeRigState(std::shared_ptr<const robot::RigProfile> profile);

}  // namespace anthesis::gui
