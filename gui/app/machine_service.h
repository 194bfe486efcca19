// The machine behind the Machine panel: one GrblClient per controller of the rig profile, and on
// the simulated rig the GRBL emulators the station starts itself, each on its own pty, so the
// real serial driver is what talks to them. Every call returns at once (the clients own their
// ports on their own threads); answers come back as futures that Poll() collects.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "calibration/base/expected.h"
#include "robot/grbl_client.h"
#include "robot/rig_profile.h"
#include "robot/sim/grbl_emulator.h"

namespace anthesis::gui {

// A finished command the operator should hear about.
struct CommandOutcome {
  std::string controller;
  std::string what;  // "home", "unlock", "jog X+10"...
  bool ok = false;
  std::string message;  // the failure, in one line
};

class MachineService {
 public:
  MachineService() = default;
  ~MachineService();  // closes every client, then stops the emulators
  MachineService(const MachineService&) = delete;
  MachineService& operator=(const MachineService&) = delete;

  // Starts an emulator on a pty for every controller whose port is "sim"; `time_scale` speeds
  // up simulated motion (tests), 1 = real time.
  Status StartSimulation(const robot::RigProfile& profile, double time_scale);
  // Closes clients and stops emulators (before another profile is loaded).
  void Reset();
  // The emulator's port for a simulated controller, else empty.
  std::string EmulatorPort(const std::string& controller) const;
  robot::sim::GrblEmulator* Emulator(const std::string& controller);

  // Serial ports to offer: the emulators' ptys, /dev/serial/by-id/*, /dev/ttyUSB*, /dev/ttyACM*.
  std::vector<std::string> ListPorts() const;

  Status Connect(const robot::ControllerProfile& controller, const std::string& port);
  void Disconnect(const std::string& controller);
  robot::GrblClient* Client(const std::string& controller);
  std::vector<std::string> ConnectedControllers() const;

  // Remembers a command's future; Poll() reports it once answered.
  void Track(const std::string& controller, const std::string& what, robot::CommandFuture future);
  std::vector<CommandOutcome> Poll();
  size_t pending_commands() const { return pending_.size(); }

 private:
  struct Tracked {
    std::string controller;
    std::string what;
    robot::CommandFuture future;
  };
  std::filesystem::path sim_dir_;
  std::map<std::string, std::unique_ptr<robot::sim::GrblEmulator>> emulators_;
  std::map<std::string, std::unique_ptr<robot::GrblClient>> clients_;
  std::vector<Tracked> pending_;
};

// The way out of a GRBL alarm, for the operator (what to press, in order).
std::string AlarmRemedy(int code, bool reset_required);

}  // namespace anthesis::gui
