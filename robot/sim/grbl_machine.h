// The simulated GRBL 1.1 controller itself, without I/O: a serial receive buffer with GRBL's
// real-time byte pick-off, GRBL's line pre-parser and protocol loop, the G-code interpreter, a
// look-ahead planner with junction deviation and trapezoidal motion, limit switches at the
// travel ends, the homing cycle, feed hold / resume, jog and jog cancel, check mode, soft reset,
// `$` settings, and the status report with its WCO/Ov refresh counters. Bytes go in through
// Receive() (the UART interrupt), time goes in through Advance() (simulated seconds), replies
// come out of TakeOutput(). GrblEmulator (grbl_emulator.h) puts it on a pseudo-terminal.
//
// It answers exactly as GRBL 1.1h (or grblHAL with six axes) does where a driver could tell the
// difference: the same replies, orders, codes, states and timings of `ok` (after planning for
// motion, after execution for G4 and M-codes), the same refusal of lines in alarm/jog states.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "robot/gcode.h"
#include "robot/grbl_protocol.h"
#include "robot/rig_profile.h"

namespace anthesis::robot::sim {

struct MachineAxis {
  char letter = 'X';
  bool rotary = false;
  double min = -200.0;       // travel (soft limits) in homed machine coordinates; switches here
  double max = 0.0;
  double max_rate = 1000.0;  // units/min
  double acceleration = 100.0;  // units/s^2
  bool homing_positive = true;
  double steps_per_unit = 80.0;
  bool has_switches = true;  // limit switches at both travel ends (false: an unused axis)
  double start_position = 0.0;  // where the carriage physically is at power-up (homed frame)
};

struct MachineOptions {
  GrblFlavour flavour = GrblFlavour::kGrbl;
  std::vector<MachineAxis> axes;  // GRBL order; at least X Y Z for the grbl flavour
  int rx_buffer_bytes = 128;      // serial RX ring size (holds one byte less)
  int planner_blocks = 16;        // planner ring size (holds one block less: `Bf:15`)
  int line_buffer = 80;           // GRBL LINE_BUFFER_SIZE (grblHAL: 256)
  bool soft_limits = true;        // $20
  bool hard_limits = true;        // $21
  bool homing_enabled = true;     // $22 (also: alarm lock at power-up)
  double homing_seek_rate = 1000.0;   // $25
  double homing_locate_rate = 100.0;  // $24
  double homing_pulloff = 1.0;        // $27
  int homing_debounce_ms = 100;       // $26
  double junction_deviation = 0.01;   // $11
  int status_mask = 1;                // $10: bit 0 MPos (else WPos), bit 1 Bf
  std::string version = "1.1h";       // banner version
  std::string build_date = "20190825";

  // From a rig profile's controller (axes padded to X Y Z for GRBL; the rest unused).
  static MachineOptions FromProfile(const ControllerProfile& profile);
  Status Validate() const;
};

// A recorded accessory change (the end-effector's outputs), in simulated time.
struct OutputEvent {
  double time_s = 0.0;
  std::string output;    // "spindle", "mist", "flood", "aux0".."auxN"
  std::string value;     // "cw 1000", "ccw 500", "off", "on"
  long line_number = 0;  // N of the line that caused it (0 without)
  std::string line;      // the line as executed
  int session = 0;       // power-on session (increments after an unplug)
};

// A line whose effect is complete: motion finished, dwell elapsed, outputs switched.
struct ExecutedLine {
  double time_s = 0.0;
  long line_number = 0;
  std::string line;
  int session = 0;
};

struct MachineCounters {
  uint64_t lines_received = 0;     // complete lines taken from the RX buffer
  uint64_t rx_overflow_bytes = 0;  // bytes dropped because the RX buffer was full
  uint64_t max_rx_used = 0;        // high-water mark of the RX buffer
  uint64_t oks_sent = 0;
  uint64_t errors_sent = 0;
  uint64_t status_reports = 0;
  uint64_t resets = 0;
  std::map<int, uint64_t> realtime;  // byte -> count
};

class GrblMachine {
 public:
  explicit GrblMachine(MachineOptions options);

  // Power-up (or the reset an Arduino does when the port opens): prints the banner.
  void PowerUp(int session);
  // Power loss: everything stops where it is, buffers and outputs are lost, nothing is said.
  void PowerLoss();
  // The UART side: bytes as they arrive. Real-time bytes act at once; others queue (or drop
  // when the RX buffer is full, as GRBL's ISR does).
  void Receive(const std::string& bytes, double now_s);
  // Runs the protocol loop and the motion for `dt_s` simulated seconds.
  void Advance(double dt_s);
  // Bytes the controller has written since the last call.
  std::string TakeOutput();

  // Faults and test hooks.
  void DropNextOks(int count) { drop_oks_ += count; }
  void TripLimitSwitch(char letter, bool positive_end);  // an obstacle presses a switch
  void ReleaseLimitSwitches();
  void RaiseAlarm(int code);
  void InjectOutput(const std::string& bytes) { output_ += bytes; }

  // Queries.
  grbl::MachineState state() const { return state_; }
  std::string StateText() const;
  const gcode::AxisValues& machine_position() const { return machine_pos_; }
  gcode::AxisValues physical_position() const;
  bool homed() const { return homed_; }
  int axis_count() const { return static_cast<int>(options_.axes.size()); }
  const MachineOptions& options() const { return options_; }
  const std::vector<OutputEvent>& outputs() const { return outputs_; }
  const std::vector<ExecutedLine>& executed() const { return executed_; }
  const MachineCounters& counters() const { return counters_; }
  double time_s() const { return time_s_; }
  double last_jog_cancel_s() const { return last_jog_cancel_s_; }  // receive time (Receive's now)
  double current_speed() const { return speed_; }  // units/s along the path
  size_t planner_size() const { return planner_.size(); }
  size_t rx_used() const { return rx_.size(); }

 private:
  struct PlanBlock {
    gcode::AxisValues target{};
    gcode::AxisValues unit{};
    double length = 0.0;
    double done = 0.0;
    double nominal = 0.0;  // units/s before overrides
    double accel = 0.0;    // units/s^2 along the path
    double max_entry = 0.0;
    double entry = 0.0;
    bool rapid = false;
    bool jog = false;
    long line_number = 0;
    std::vector<std::pair<std::string, long>> completes;  // lines done when this block is
  };
  struct Pending {
    std::string line;
    gcode::Execution ex;
    bool jog = false;
    bool synced = false;
    bool outputs_done = false;
    double dwell_left = -1.0;
    size_t next_segment = 0;
  };
  enum class HomingPhase { kSeek, kPulloff, kLocate, kFinalPulloff, kDone };

  void Emit(const std::string& line) { output_ += line + "\r\n"; }
  void AdvanceChunk(double dt_s);
  void SendOk();
  void SendError(int code);
  void Reset(bool from_power_up);
  void Alarm(int code, bool critical);
  void ReportStatus();
  void ProcessLines();
  bool ReadLine(std::string* line, bool* overflow);
  void ExecuteLine(const std::string& line, bool overflow);
  void ExecuteSystem(const std::string& line);
  void ExecuteSetting(const std::string& line);
  bool ContinuePending();
  void StartPending(const std::string& line, gcode::Execution ex, bool jog);
  bool QueueSegment(const gcode::Segment& segment, bool jog,
                    const std::pair<std::string, long>* completes);
  void ApplyOutputs(const Pending& p);
  void RecordExecuted(const std::string& line, long line_number);
  void Replan();
  void StepMotion(double dt);
  void CheckSwitches();
  bool SwitchPressed(int axis) const;  // beyond the travel end (or pressed by a fault)
  void StartHoming();
  void StepHoming(double dt);
  void FinishMotionStop();
  void PrintSettings();
  void PrintParameters();
  double Setting(int id) const;
  gcode::AxisSetup InterpreterSetup() const;
  bool Moving() const;

  MachineOptions options_;
  int axes_ = 3;
  std::map<int, double> settings_;
  gcode::Interpreter interpreter_;
  std::string output_;
  std::deque<char> rx_;
  std::string line_;             // line being assembled by the pre-parser
  bool line_overflow_ = false;
  bool in_comment_paren_ = false;
  bool in_comment_semicolon_ = false;
  std::optional<Pending> pending_;
  std::deque<PlanBlock> planner_;
  double speed_ = 0.0;
  gcode::AxisValues machine_pos_{};
  gcode::AxisValues offset_{};   // machine = physical + offset
  grbl::MachineState state_ = grbl::MachineState::kIdle;
  int substate_ = -1;
  bool critical_ = false;        // hard/soft limit: only a reset is accepted
  bool check_mode_ = false;
  bool homed_ = false;
  bool holding_ = false;         // feed hold or jog cancel deceleration in progress
  bool hold_complete_ = false;
  bool jog_cancel_ = false;
  bool program_pause_ = false;   // M0 waiting for cycle start
  bool status_requested_ = false;
  bool reset_requested_ = false;
  bool feed_hold_requested_ = false;
  bool cycle_start_requested_ = false;
  bool jog_cancel_requested_ = false;
  bool door_requested_ = false;
  bool reset_to_alarm_ = false;
  int feed_override_ = 100, rapid_override_ = 100, spindle_override_ = 100;
  bool overrides_changed_ = true;
  bool wco_changed_ = true;
  int wco_counter_ = 0, ov_counter_ = 1;
  int spindle_ = 5;
  double spindle_speed_ = 0.0;
  bool mist_ = false, flood_ = false;
  uint32_t aux_ = 0;
  std::array<int, gcode::kMaxAxes> forced_switch_{};  // +1 / -1 pressed by a fault, 0 none
  std::array<bool, gcode::kMaxAxes> switch_was_pressed_{};
  // Homing.
  HomingPhase homing_phase_ = HomingPhase::kDone;
  std::vector<int> homing_groups_current_;
  std::vector<std::vector<int>> homing_groups_;
  size_t homing_group_index_ = 0;
  double homing_phase_travel_ = 0.0;
  double homing_pause_ = 0.0;
  double time_s_ = 0.0;
  double last_jog_cancel_s_ = -1.0;
  int drop_oks_ = 0;
  int session_ = 0;
  std::vector<OutputEvent> outputs_;
  std::vector<ExecutedLine> executed_;
  MachineCounters counters_;
};

}  // namespace anthesis::robot::sim
