// A simulated GRBL controller on a pseudo-terminal, running in its own thread: the in-process
// form that tests and the GUI start (`anthesis sim gantry|arm` wraps the same class). The
// client under test opens port() like a real serial device.
//
// Faults on demand (thread-safe methods, or text commands on the optional unix control socket):
// unplug (the board loses power and the pty closes, mid-move if moving; it comes back after a
// delay as a new pty behind the same link), garbage bytes, dropped `ok`s, a stall (the
// controller hangs and answers nothing), a limit switch pressed by an obstacle, an alarm.
// The end-effector's outputs (M3/M5, M7/M8/M9, M62-M65) and every completed line are recorded
// with simulated time and the power-on session, for tests to compare with what was sent.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "robot/sim/grbl_machine.h"
#include "robot/sim/pty.h"

namespace anthesis::robot::sim {

struct EmulatorOptions {
  MachineOptions machine;
  double time_scale = 1.0;        // simulated seconds per real second (10 = ten times faster)
  std::string pty_link;           // a symlink to the current pty (kept across unplugs)
  std::string control_socket;     // unix socket for fault and query commands (optional)
  std::string events_log;         // JSON-lines file of output events and executed lines
  bool reset_on_open = true;      // opening the port resets the board, as on an Arduino
  Status Validate() const;
};

struct EmulatorSnapshot {
  grbl::MachineState state = grbl::MachineState::kUnknown;
  std::string state_text;
  gcode::AxisValues machine_position{};
  gcode::AxisValues physical_position{};
  int axis_count = 3;
  bool homed = false;
  bool client_attached = false;
  bool powered = true;            // false during a simulated unplug
  int session = 0;
  double sim_time_s = 0.0;
  size_t planner_blocks = 0;
  size_t rx_used = 0;
  MachineCounters counters;
  double last_jog_cancel_s = -1.0;  // steady-clock seconds (robot::NowUs()/1e6) of the last 0x85
};

class GrblEmulator {
 public:
  explicit GrblEmulator(EmulatorOptions options);
  ~GrblEmulator();
  GrblEmulator(const GrblEmulator&) = delete;
  GrblEmulator& operator=(const GrblEmulator&) = delete;

  // Creates the pty (and link, socket) and starts the thread.
  Status Start();
  // Stops the thread, closes the pty, removes the link and socket. Idempotent.
  void Stop();
  bool running() const { return running_.load(); }
  // What a client opens: the link when one was asked for, else the current /dev/pts/N.
  std::string port() const;

  // Faults.
  void Unplug(int replug_after_ms = 500);
  void SendGarbage(const std::string& bytes = "");  // empty: a burst of random binary bytes
  void DropOks(int count);
  void Stall(int duration_ms);
  void TripLimit(char axis, bool positive_end);
  void ReleaseLimits();
  void RaiseAlarm(int code);

  // Observation.
  EmulatorSnapshot Snapshot() const;
  std::vector<OutputEvent> Outputs() const;
  std::vector<ExecutedLine> Executed() const;
  // Handles one control-channel command ("unplug 300", "state", ...) and returns the reply.
  std::string HandleCommand(const std::string& command);

 private:
  void Run();
  void ServeControl();
  void LogNewEvents();

  EmulatorOptions options_;
  mutable std::mutex mutex_;
  std::unique_ptr<GrblMachine> machine_;
  std::unique_ptr<PseudoTerminal> pty_;
  std::thread thread_;
  std::thread control_thread_;
  int control_fd_ = -1;
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::string pending_output_;
  bool attached_ = false;
  bool powered_ = true;
  int session_ = 0;
  int64_t close_pty_at_us_ = -1;
  int64_t replug_at_us_ = -1;
  int64_t stall_until_us_ = -1;
  size_t logged_outputs_ = 0;
  size_t logged_executed_ = 0;
  uint32_t garbage_seed_ = 12345;
};

}  // namespace anthesis::robot::sim
