#include "robot/sim/grbl_machine.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "robot/grbl_protocol.h"

namespace anthesis::robot::sim {

using grbl::MachineState;

namespace {

// A switch closes this far past the travel end (homing snaps to that point), and a hard limit
// fires only beyond twice that, so a move to exactly the travel end never trips it.
constexpr double kSwitchEpsilon = 1e-6;
constexpr double kMinSubstep = 0.0005;   // simulated seconds per motion integration step

std::string Fixed(double value, int decimals) {
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  std::string s(buffer);
  if (s == "-0.000" || s == "-0.0000" || s == "-0") s = s.substr(1);
  return s;
}

bool IsIntegerSetting(int id) {
  return id <= 6 || id == 10 || id == 13 || (id >= 20 && id <= 23) || id == 26 || id == 32;
}

}  // namespace

MachineOptions MachineOptions::FromProfile(const ControllerProfile& profile) {
  MachineOptions o;
  o.flavour = profile.flavour;
  o.rx_buffer_bytes = profile.rx_buffer_bytes;
  o.planner_blocks = profile.flavour == GrblFlavour::kGrbl ? 16 : 36;
  o.line_buffer = profile.flavour == GrblFlavour::kGrbl ? 80 : 256;
  o.soft_limits = profile.soft_limits;
  o.hard_limits = profile.hard_limits;
  o.homing_enabled = profile.homing.enabled;
  o.homing_seek_rate = profile.homing.seek_rate;
  o.homing_locate_rate = profile.homing.locate_rate;
  o.homing_pulloff = profile.homing.pulloff;
  o.homing_debounce_ms = profile.homing.debounce_ms;
  o.junction_deviation = profile.junction_deviation_mm;
  if (profile.flavour != GrblFlavour::kGrbl) o.version = "1.1f";
  // GRBL always has X, Y and Z; axes the profile does not use are present but idle.
  const int count = std::max<int>(3, [&] {
    int highest = 0;
    for (const auto& a : profile.axes) highest = std::max(highest, GrblAxisIndex(a.letter) + 1);
    return highest;
  }());
  for (int i = 0; i < count; ++i) {
    MachineAxis axis;
    axis.letter = kGrblAxisOrder[i];
    const AxisProfile* declared = profile.FindAxis(axis.letter);
    if (declared != nullptr) {
      axis.rotary = declared->units == AxisUnits::kDegrees;
      axis.min = declared->min;
      axis.max = declared->max;
      axis.max_rate = declared->max_rate;
      axis.acceleration = declared->acceleration;
      axis.homing_positive = declared->homing_positive;
      axis.steps_per_unit = declared->steps_per_unit;
      // Power up a little inside the travel from the homing end, as a machine parked there.
      const double home = declared->HomePosition(profile.homing.pulloff);
      const double inward = 0.1 * declared->travel();
      axis.start_position = declared->homing_positive ? home - inward : home + inward;
      axis.has_switches = true;
    } else {
      axis.min = 0.0;
      axis.max = 0.0;
      axis.max_rate = 1000.0;
      axis.acceleration = 100.0;
      axis.has_switches = false;
      axis.start_position = 0.0;
    }
    o.axes.push_back(axis);
  }
  return o;
}

Status MachineOptions::Validate() const {
  if (axes.empty() || axes.size() > static_cast<size_t>(gcode::kMaxAxes)) {
    return MakeError(ErrorCode::kInvalidArgument, "emulator needs 1..9 axes");
  }
  if (flavour == GrblFlavour::kGrbl && axes.size() != 3) {
    return MakeError(ErrorCode::kInvalidArgument, "GRBL 1.1 has exactly 3 axes (use grblhal for more)");
  }
  if (rx_buffer_bytes < 16 || planner_blocks < 2 || line_buffer < 16) {
    return MakeError(ErrorCode::kInvalidArgument, "emulator buffers too small");
  }
  for (const auto& a : axes) {
    if (!(a.max >= a.min) || !(a.max_rate > 0) || !(a.acceleration > 0)) {
      return MakeError(ErrorCode::kInvalidArgument, std::string("emulator axis ") + a.letter + " is invalid");
    }
  }
  return Status::Ok();
}

GrblMachine::GrblMachine(MachineOptions options)
    : options_(std::move(options)), axes_(static_cast<int>(options_.axes.size())),
      interpreter_(gcode::AxisSetup{}) {
  settings_ = {{0, 10}, {1, 25}, {2, 0}, {3, 0}, {4, 0}, {5, 0}, {6, 0},
               {10, static_cast<double>(options_.status_mask)}, {11, options_.junction_deviation},
               {12, 0.002}, {13, 0}, {20, options_.soft_limits ? 1.0 : 0.0},
               {21, options_.hard_limits ? 1.0 : 0.0}, {22, options_.homing_enabled ? 1.0 : 0.0},
               {24, options_.homing_locate_rate}, {25, options_.homing_seek_rate},
               {26, static_cast<double>(options_.homing_debounce_ms)}, {27, options_.homing_pulloff},
               {30, 1000}, {31, 0}, {32, 0}};
  int dir_mask = 0;
  for (int i = 0; i < axes_; ++i) {
    const MachineAxis& a = options_.axes[i];
    if (!a.homing_positive) dir_mask |= 1 << i;
    settings_[100 + i] = a.steps_per_unit;
    settings_[110 + i] = a.max_rate;
    settings_[120 + i] = a.acceleration;
    settings_[130 + i] = a.max - a.min;
  }
  settings_[23] = dir_mask;
  interpreter_.set_setup(InterpreterSetup());
  // Physical start: the carriage is wherever it was parked.
  for (int i = 0; i < axes_; ++i) offset_[i] = -options_.axes[i].start_position;
}

double GrblMachine::Setting(int id) const {
  const auto it = settings_.find(id);
  return it == settings_.end() ? 0.0 : it->second;
}

gcode::AxisSetup GrblMachine::InterpreterSetup() const {
  gcode::AxisSetup s;
  s.axis_count = axes_;
  for (int i = 0; i < axes_; ++i) {
    s.rotary[i] = options_.axes[i].rotary;
    s.max_rate[i] = options_.axes[i].max_rate;
    s.travel_min[i] = options_.axes[i].min;
    s.travel_max[i] = options_.axes[i].max;
  }
  s.soft_limits = Setting(20) != 0.0;
  s.arc_tolerance_mm = Setting(12);
  s.parse.axis_count = axes_;
  s.parse.allow_aux_outputs = options_.flavour != GrblFlavour::kGrbl;
  return s;
}

gcode::AxisValues GrblMachine::physical_position() const {
  gcode::AxisValues p{};
  for (int i = 0; i < axes_; ++i) p[i] = machine_pos_[i] - offset_[i];
  return p;
}

std::string GrblMachine::TakeOutput() {
  std::string out;
  out.swap(output_);
  return out;
}

void GrblMachine::SendOk() {
  if (drop_oks_ > 0) {
    --drop_oks_;  // fault: the line ran, its `ok` is lost
    return;
  }
  ++counters_.oks_sent;
  Emit("ok");
}

void GrblMachine::SendError(int code) {
  ++counters_.errors_sent;
  Emit("error:" + std::to_string(code));
}

void GrblMachine::PowerUp(int session) {
  session_ = session;
  // Power loss: GRBL forgets the position (it counts steps from zero again).
  for (int i = 0; i < axes_; ++i) {
    const double physical = machine_pos_[i] - offset_[i];
    machine_pos_[i] = 0.0;
    offset_[i] = -physical;
  }
  homed_ = false;
  reset_to_alarm_ = Setting(22) != 0.0;  // homing enabled: alarm lock at power-up
  Reset(/*from_power_up=*/true);
}

void GrblMachine::PowerLoss() {
  for (const char* output : {"spindle", "mist", "flood"}) {
    const bool on = (std::string(output) == "spindle") ? spindle_ != 5
                                                       : (std::string(output) == "mist" ? mist_ : flood_);
    if (on) outputs_.push_back({time_s_, output, "off", 0, "power loss", session_});
  }
  spindle_ = 5;
  mist_ = flood_ = false;
  aux_ = 0;
  rx_.clear();
  line_.clear();
  pending_.reset();
  planner_.clear();
  speed_ = 0.0;
  holding_ = hold_complete_ = jog_cancel_ = false;
  homing_phase_ = HomingPhase::kDone;
  output_.clear();
  state_ = MachineState::kIdle;
  critical_ = false;
}

void GrblMachine::Reset(bool from_power_up) {
  ++counters_.resets;
  rx_.clear();
  line_.clear();
  line_overflow_ = in_comment_paren_ = in_comment_semicolon_ = false;
  pending_.reset();
  planner_.clear();
  speed_ = 0.0;
  holding_ = hold_complete_ = jog_cancel_ = program_pause_ = false;
  status_requested_ = feed_hold_requested_ = cycle_start_requested_ = false;
  jog_cancel_requested_ = door_requested_ = reset_requested_ = false;
  critical_ = false;
  check_mode_ = false;
  homing_phase_ = HomingPhase::kDone;
  feed_override_ = rapid_override_ = spindle_override_ = 100;
  overrides_changed_ = wco_changed_ = true;
  wco_counter_ = 0;
  ov_counter_ = 1;
  // Outputs switch off on reset (spindle and coolant disabled).
  if (spindle_ != 5 || mist_ || flood_ || aux_ != 0) {
    if (spindle_ != 5) outputs_.push_back({time_s_, "spindle", "off", 0, "reset", session_});
    if (mist_) outputs_.push_back({time_s_, "mist", "off", 0, "reset", session_});
    if (flood_) outputs_.push_back({time_s_, "flood", "off", 0, "reset", session_});
    for (int i = 0; i < 32; ++i) {
      if (aux_ & (1u << i)) outputs_.push_back({time_s_, "aux" + std::to_string(i), "off", 0, "reset", session_});
    }
  }
  spindle_ = 5;
  spindle_speed_ = 0.0;
  mist_ = flood_ = false;
  aux_ = 0;
  interpreter_.ResetModal();
  interpreter_.SetPosition(machine_pos_);
  Emit("");
  if (options_.flavour == GrblFlavour::kGrbl) {
    Emit("Grbl " + options_.version + " ['$' for help]");
  } else {
    Emit("GrblHAL " + options_.version + " ['$' or '$HELP' for help]");
  }
  if (reset_to_alarm_ || state_ == MachineState::kAlarm || state_ == MachineState::kSleep) {
    state_ = MachineState::kAlarm;
    Emit("[MSG:'$H'|'$X' to unlock]");
  } else {
    state_ = MachineState::kIdle;
  }
  substate_ = -1;
  reset_to_alarm_ = false;
  (void)from_power_up;
}

void GrblMachine::Alarm(int code, bool critical) {
  Emit("ALARM:" + std::to_string(code));
  state_ = MachineState::kAlarm;
  substate_ = -1;
  homed_ = homed_ && !grbl::AlarmLosesPosition(code);
  planner_.clear();
  pending_.reset();
  speed_ = 0.0;
  holding_ = hold_complete_ = jog_cancel_ = false;
  homing_phase_ = HomingPhase::kDone;
  interpreter_.SetPosition(machine_pos_);
  if (critical) {
    critical_ = true;  // hard/soft limit: wait for the user's reset
    Emit("[MSG:Reset to continue]");
    return;
  }
  // Every other GRBL alarm is raised together with a reset: banner and alarm lock follow.
  reset_to_alarm_ = true;
  Reset(false);
}

void GrblMachine::RaiseAlarm(int code) { Alarm(code, code == 1 || code == 2); }

void GrblMachine::TripLimitSwitch(char letter, bool positive_end) {
  const int axis = GrblAxisIndex(letter);
  if (axis < 0 || axis >= axes_) return;
  forced_switch_[axis] = positive_end ? 1 : -1;
}

void GrblMachine::ReleaseLimitSwitches() { forced_switch_.fill(0); }

bool GrblMachine::Moving() const {
  return speed_ > 1e-9 || state_ == MachineState::kHome ||
         (holding_ && !hold_complete_);
}

std::string GrblMachine::StateText() const {
  std::string s = grbl::MachineStateName(state_);
  if ((state_ == MachineState::kHold || state_ == MachineState::kDoor) && substate_ >= 0) {
    s += ":" + std::to_string(substate_);
  }
  return s;
}

void GrblMachine::Receive(const std::string& bytes, double now_s) {
  // Overrides: GRBL's limits are 10..200 % (feed, spindle); rapids take 25, 50 or 100 %.
  auto set_override = [this](int& value, int wanted) {
    value = std::clamp(wanted, 10, 200);
    overrides_changed_ = true;
  };
  // Coolant toggles act in idle, run and hold only.
  auto toggle = [this](bool& output, const char* name) {
    if (state_ != MachineState::kIdle && state_ != MachineState::kRun && state_ != MachineState::kHold) return;
    output = !output;
    outputs_.push_back({time_s_, name, output ? "on" : "off", 0, "override", session_});
    overrides_changed_ = true;
  };
  for (const char ch : bytes) {
    const auto c = static_cast<uint8_t>(ch);
    if (grbl::IsRealtimeByte(c) || c == grbl::realtime::kSafetyDoor) {
      ++counters_.realtime[c];
      switch (c) {
        case grbl::realtime::kStatusQuery: status_requested_ = true; break;
        case grbl::realtime::kCycleStart: cycle_start_requested_ = true; break;
        case grbl::realtime::kFeedHold: feed_hold_requested_ = true; break;
        case grbl::realtime::kSoftReset: reset_requested_ = true; break;
        case grbl::realtime::kSafetyDoor: door_requested_ = true; break;
        case grbl::realtime::kJogCancel:
          jog_cancel_requested_ = true;
          last_jog_cancel_s_ = now_s;
          break;
        case grbl::realtime::kFeedOverrideReset: set_override(feed_override_, 100); break;
        case grbl::realtime::kFeedOverridePlus10: set_override(feed_override_, feed_override_ + 10); break;
        case grbl::realtime::kFeedOverrideMinus10: set_override(feed_override_, feed_override_ - 10); break;
        case grbl::realtime::kFeedOverridePlus1: set_override(feed_override_, feed_override_ + 1); break;
        case grbl::realtime::kFeedOverrideMinus1: set_override(feed_override_, feed_override_ - 1); break;
        case grbl::realtime::kRapidOverride100: set_override(rapid_override_, 100); break;
        case grbl::realtime::kRapidOverride50: set_override(rapid_override_, 50); break;
        case grbl::realtime::kRapidOverride25: set_override(rapid_override_, 25); break;
        case grbl::realtime::kSpindleOverrideReset: set_override(spindle_override_, 100); break;
        case grbl::realtime::kSpindleOverridePlus10: set_override(spindle_override_, spindle_override_ + 10); break;
        case grbl::realtime::kSpindleOverrideMinus10: set_override(spindle_override_, spindle_override_ - 10); break;
        case grbl::realtime::kSpindleOverridePlus1: set_override(spindle_override_, spindle_override_ + 1); break;
        case grbl::realtime::kSpindleOverrideMinus1: set_override(spindle_override_, spindle_override_ - 1); break;
        case grbl::realtime::kFloodToggle: toggle(flood_, "flood"); break;
        case grbl::realtime::kMistToggle: toggle(mist_, "mist"); break;
        default: break;  // other extended bytes are ignored by GRBL
      }
      continue;
    }
    // The RX ring holds one byte less than its size; GRBL's ISR drops bytes when it is full.
    if (rx_.size() + 1 >= static_cast<size_t>(options_.rx_buffer_bytes)) {
      ++counters_.rx_overflow_bytes;
      continue;
    }
    rx_.push_back(ch);
    counters_.max_rx_used = std::max<uint64_t>(counters_.max_rx_used, rx_.size());
  }
}

bool GrblMachine::ReadLine(std::string* line, bool* overflow) {
  // GRBL's pre-parser: drops spaces and control characters and comments, upper-cases letters,
  // and flags lines longer than its line buffer.
  while (!rx_.empty()) {
    const char c = rx_.front();
    rx_.pop_front();
    if (c == '\n' || c == '\r') {
      *line = line_;
      *overflow = line_overflow_;
      line_.clear();
      line_overflow_ = in_comment_paren_ = in_comment_semicolon_ = false;
      return true;
    }
    if (in_comment_paren_) {
      if (c == ')') in_comment_paren_ = false;
      continue;
    }
    if (in_comment_semicolon_) continue;
    if (c <= ' ') continue;
    if (c == '/') continue;  // block delete: not supported, ignored
    if (c == '(') {
      in_comment_paren_ = true;
      continue;
    }
    if (c == ';') {
      in_comment_semicolon_ = true;
      continue;
    }
    if (line_.size() >= static_cast<size_t>(options_.line_buffer - 1)) {
      line_overflow_ = true;
      continue;
    }
    line_.push_back((c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c);
  }
  return false;
}

void GrblMachine::RecordExecuted(const std::string& line, long line_number) {
  executed_.push_back({time_s_, line_number, line, session_});
}

void GrblMachine::ExecuteLine(const std::string& line, bool overflow) {
  ++counters_.lines_received;
  if (overflow) {
    SendError(11);
    return;
  }
  if (line.empty()) {
    SendOk();
    return;
  }
  if (line[0] == '$') {
    ExecuteSystem(line);
    return;
  }
  if (state_ == MachineState::kAlarm || state_ == MachineState::kJog) {
    SendError(9);
    return;
  }
  auto parsed = gcode::ParseBlock(line, InterpreterSetup().parse);
  if (std::holds_alternative<gcode::GcodeError>(parsed)) {
    SendError(std::get<gcode::GcodeError>(parsed).grbl_code);
    return;
  }
  auto result = interpreter_.Execute(std::get<gcode::Block>(parsed));
  if (std::holds_alternative<gcode::GcodeError>(result)) {
    const int code = std::get<gcode::GcodeError>(result).grbl_code;
    if (code == -2) {
      // Soft limit on G-code motion (also in check mode): GRBL stops, alarms and waits for a
      // reset; the line gets no `ok`.
      Alarm(2, /*critical=*/true);
      return;
    }
    SendError(code);
    return;
  }
  gcode::Execution ex = std::get<gcode::Execution>(result);
  if (check_mode_) {
    RecordExecuted(line, std::get<gcode::Block>(parsed).line_number.value_or(0));
    SendOk();
    return;
  }
  StartPending(line, std::move(ex), false);
}

void GrblMachine::StartPending(const std::string& line, gcode::Execution ex, bool jog) {
  Pending p;
  p.line = line;
  p.dwell_left = ex.dwell_s;
  p.ex = std::move(ex);
  p.jog = jog;
  pending_ = std::move(p);
  if (ContinuePending()) pending_.reset();
}

void GrblMachine::ApplyOutputs(const Pending& p) {
  long n = 0;
  if (!p.ex.segments.empty()) n = p.ex.segments.front().line_number;
  auto parsed = gcode::ParseBlock(p.line, InterpreterSetup().parse);
  if (std::holds_alternative<gcode::Block>(parsed)) n = std::get<gcode::Block>(parsed).line_number.value_or(0);
  if (p.ex.spindle && *p.ex.spindle != spindle_) {
    spindle_ = *p.ex.spindle;
    spindle_speed_ = p.ex.spindle_speed.value_or(spindle_speed_);
    const std::string value = spindle_ == 5 ? "off"
                                            : std::string(spindle_ == 3 ? "cw " : "ccw ") +
                                                  Fixed(spindle_speed_, 0);
    outputs_.push_back({time_s_, "spindle", value, n, p.line, session_});
    overrides_changed_ = true;
  } else if (p.ex.spindle_speed && spindle_ != 5 && *p.ex.spindle_speed != spindle_speed_) {
    spindle_speed_ = *p.ex.spindle_speed;
    outputs_.push_back({time_s_, "spindle", std::string(spindle_ == 3 ? "cw " : "ccw ") +
                                                Fixed(spindle_speed_, 0), n, p.line, session_});
  }
  if (p.ex.coolant_changed) {
    if (p.ex.mist != mist_) outputs_.push_back({time_s_, "mist", p.ex.mist ? "on" : "off", n, p.line, session_});
    if (p.ex.flood != flood_) outputs_.push_back({time_s_, "flood", p.ex.flood ? "on" : "off", n, p.line, session_});
    if (p.ex.mist != mist_ || p.ex.flood != flood_) overrides_changed_ = true;
    mist_ = p.ex.mist;
    flood_ = p.ex.flood;
  }
  for (const auto& [index, on] : p.ex.aux_changes) {
    if (index < 0 || index > 31) continue;
    const bool was = (aux_ >> index) & 1u;
    if (was == on) continue;
    aux_ = on ? (aux_ | (1u << index)) : (aux_ & ~(1u << index));
    outputs_.push_back({time_s_, "aux" + std::to_string(index), on ? "on" : "off", n, p.line, session_});
  }
}

bool GrblMachine::ContinuePending() {
  Pending& p = *pending_;
  if (p.ex.synchronise && !p.synced) {
    // protocol_buffer_synchronize(): wait until all queued motion has finished.
    if (!planner_.empty() || Moving() || state_ == MachineState::kHold) return false;
    p.synced = true;
  }
  if (!p.outputs_done) {
    ApplyOutputs(p);
    p.outputs_done = true;
    if (p.ex.program_flow && (*p.ex.program_flow == 0 || *p.ex.program_flow == 1)) {
      // M0/M1: a feed hold from idle; GRBL answers the line only after the cycle start.
      state_ = MachineState::kHold;
      substate_ = 0;
      holding_ = true;
      hold_complete_ = true;
      program_pause_ = true;
      return false;
    }
    if (p.ex.program_flow && (*p.ex.program_flow == 2 || *p.ex.program_flow == 30)) {
      Emit("[MSG:Pgm End]");
    }
  }
  if (p.dwell_left > 0.0) return false;  // counted down in Advance()
  // Motion: each segment needs a free planner block; the line is done with its last one.
  while (p.next_segment < p.ex.segments.size()) {
    const bool last = p.next_segment + 1 == p.ex.segments.size();
    const std::pair<std::string, long> completes(p.line, p.ex.segments.back().line_number);
    if (!QueueSegment(p.ex.segments[p.next_segment], p.jog, last ? &completes : nullptr)) return false;
    ++p.next_segment;
  }
  if (p.ex.segments.empty()) {
    long n = 0;
    auto parsed = gcode::ParseBlock(p.line, InterpreterSetup().parse);
    if (std::holds_alternative<gcode::Block>(parsed)) n = std::get<gcode::Block>(parsed).line_number.value_or(0);
    RecordExecuted(p.line, n);
  }
  SendOk();
  return true;
}

bool GrblMachine::QueueSegment(const gcode::Segment& segment, bool jog,
                               const std::pair<std::string, long>* completes) {
  if (planner_.size() + 1 >= static_cast<size_t>(options_.planner_blocks)) return false;
  PlanBlock b;
  const gcode::AxisValues start = planner_.empty() ? machine_pos_ : planner_.back().target;
  b.target = segment.target;
  double length_sq = 0.0;
  for (int a = 0; a < axes_; ++a) length_sq += (b.target[a] - start[a]) * (b.target[a] - start[a]);
  b.length = std::sqrt(length_sq);
  if (b.length < 1e-9) {
    // Zero-length moves are dropped by GRBL's planner; the line still completes.
    if (completes != nullptr) {
      if (planner_.empty()) {
        RecordExecuted(completes->first, completes->second);
      } else {
        planner_.back().completes.push_back(*completes);  // done with the previous block
      }
    }
    return true;
  }
  double rate_limit = 1e300;
  double accel_limit = 1e300;
  for (int a = 0; a < axes_; ++a) {
    b.unit[a] = (b.target[a] - start[a]) / b.length;
    const double share = std::fabs(b.unit[a]);
    if (share > 1e-12) {
      rate_limit = std::min(rate_limit, options_.axes[a].max_rate / 60.0 / share);
      accel_limit = std::min(accel_limit, options_.axes[a].acceleration / share);
    }
  }
  b.rapid = segment.rapid;
  b.jog = jog;
  b.nominal = segment.rapid ? rate_limit : std::min(segment.feed / 60.0, rate_limit);
  b.accel = accel_limit;
  b.line_number = segment.line_number;
  if (completes != nullptr) b.completes.push_back(*completes);
  // Junction speed with the previous block (GRBL's junction deviation model).
  if (!planner_.empty()) {
    const PlanBlock& prev = planner_.back();
    double cos_theta = 0.0;
    for (int a = 0; a < axes_; ++a) cos_theta -= prev.unit[a] * b.unit[a];
    if (cos_theta > 0.999999) {
      b.max_entry = 0.0;  // a full reversal
    } else if (cos_theta < -0.999999) {
      b.max_entry = 1e300;  // straight on
    } else {
      const double sin_half = std::sqrt(0.5 * (1.0 - cos_theta));
      const double accel = std::min(prev.accel, b.accel);
      b.max_entry = std::sqrt(accel * Setting(11) * sin_half / (1.0 - sin_half));
    }
    b.max_entry = std::min({b.max_entry, b.nominal, prev.nominal});
  } else {
    b.max_entry = 0.0;
  }
  planner_.push_back(b);
  Replan();
  return true;
}

void GrblMachine::Replan() {
  if (planner_.empty()) return;
  const size_t n = planner_.size();
  // Backward pass: every block must be able to stop by the end of the queue.
  double exit = 0.0;
  for (size_t k = n; k-- > 1;) {
    PlanBlock& b = planner_[k];
    b.entry = std::min(b.max_entry, std::sqrt(exit * exit + 2.0 * b.accel * b.length));
    exit = b.entry;
  }
  // Forward pass from the executing block's current speed.
  double speed = speed_;
  double remaining = planner_[0].length - planner_[0].done;
  double accel = planner_[0].accel;
  for (size_t k = 1; k < n; ++k) {
    PlanBlock& b = planner_[k];
    b.entry = std::min(b.entry, std::sqrt(speed * speed + 2.0 * accel * remaining));
    speed = b.entry;
    remaining = b.length;
    accel = b.accel;
  }
}

void GrblMachine::StepMotion(double dt) {
  while (dt > 1e-12 && !planner_.empty()) {
    PlanBlock& b = planner_[0];
    const double remaining = b.length - b.done;
    const double exit = planner_.size() > 1 ? planner_[1].entry : 0.0;
    const double override_factor =
        b.jog ? 1.0 : (b.rapid ? rapid_override_ : feed_override_) / 100.0;
    const double nominal = b.nominal * override_factor;
    double v = speed_;
    if (holding_) {
      v = std::max(0.0, v - b.accel * dt);
    } else {
      const double cap = std::sqrt(exit * exit + 2.0 * b.accel * remaining);
      const double target = std::min(nominal, cap);
      v = v < target ? std::min(v + b.accel * dt, target) : target;
    }
    const double ds = 0.5 * (speed_ + v) * dt;
    if (ds >= remaining && remaining > 0.0) {
      // Block done; carry the unused time into the next block.
      const double used = (speed_ + v) > 1e-12 ? 2.0 * remaining / (speed_ + v) : dt;
      machine_pos_ = b.target;
      speed_ = v;
      for (const auto& [line, n] : b.completes) RecordExecuted(line, n);
      planner_.pop_front();
      if (planner_.empty()) speed_ = 0.0;
      dt -= std::min(dt, std::max(used, 1e-9));
      CheckSwitches();
      if (state_ == MachineState::kAlarm) return;
      continue;
    }
    for (int a = 0; a < axes_; ++a) machine_pos_[a] += b.unit[a] * ds;
    b.done += ds;
    speed_ = v;
    dt = 0.0;
    CheckSwitches();
    if (state_ == MachineState::kAlarm) return;
    if (holding_ && speed_ <= 0.0) return;
  }
}

bool GrblMachine::SwitchPressed(int a) const {
  const MachineAxis& axis = options_.axes[a];
  const double p = machine_pos_[a] - offset_[a];
  return forced_switch_[a] != 0 ||
         (axis.has_switches && (p > axis.max + 2 * kSwitchEpsilon || p < axis.min - 2 * kSwitchEpsilon));
}

void GrblMachine::CheckSwitches() {
  for (int a = 0; a < axes_; ++a) {
    const bool pressed = SwitchPressed(a);
    const bool edge = pressed && !switch_was_pressed_[a];
    switch_was_pressed_[a] = pressed;
    if (edge && Setting(21) != 0.0 && state_ != MachineState::kHome && !critical_) {
      // Hard limit: immediate stop, position lost, reset required.
      Alarm(1, /*critical=*/true);
      return;
    }
  }
}

void GrblMachine::FinishMotionStop() {
  // End of a hold. Jog cancel flushes the queued jog motion and returns to idle.
  if (jog_cancel_) {
    // GRBL flushes the planned jog motion; a jog line still waiting for planner room (or still
    // in the RX buffer) is parsed afterwards and runs: senders must not leave any in flight.
    planner_.clear();
    interpreter_.SetPosition(machine_pos_);
    jog_cancel_ = false;
    holding_ = hold_complete_ = false;
    state_ = MachineState::kIdle;
    substate_ = -1;
    return;
  }
  hold_complete_ = true;
  substate_ = 0;
}

void GrblMachine::ReportStatus() {
  ++counters_.status_reports;
  const bool mpos = (static_cast<int>(Setting(10)) & 1) != 0;
  const bool inches = Setting(13) != 0.0;
  const int decimals = inches ? 4 : 3;
  auto fmt = [&](int a, double v) {
    return Fixed((inches && !options_.axes[a].rotary) ? v / 25.4 : v, decimals);
  };
  const gcode::AxisValues wco = interpreter_.WorkOffset();
  std::string s = "<" + StateText() + "|" + (mpos ? "MPos:" : "WPos:");
  for (int a = 0; a < axes_; ++a) {
    if (a) s += ",";
    s += fmt(a, mpos ? machine_pos_[a] : machine_pos_[a] - wco[a]);
  }
  if ((static_cast<int>(Setting(10)) & 2) != 0) {
    const int free_blocks = options_.planner_blocks - 1 - static_cast<int>(planner_.size());
    const int free_rx = options_.rx_buffer_bytes - static_cast<int>(rx_.size());
    s += "|Bf:" + std::to_string(free_blocks) + "," + std::to_string(free_rx);
  }
  if (options_.flavour != GrblFlavour::kGrbl && !planner_.empty() && planner_[0].line_number > 0) {
    s += "|Ln:" + std::to_string(planner_[0].line_number);
  }
  s += "|FS:" + Fixed(speed_ * 60.0 / (inches ? 25.4 : 1.0), 0) + "," +
       Fixed(spindle_ != 5 ? spindle_speed_ * spindle_override_ / 100.0 : 0.0, 0);
  std::string pins;
  for (int a = 0; a < axes_; ++a) {
    if (SwitchPressed(a)) pins.push_back(options_.axes[a].letter);
  }
  if (!pins.empty()) s += "|Pn:" + pins;
  // WCO every 10 (idle) or 30 (busy) reports, or at once after a change; Ov likewise but
  // every 10/20 and never in the same report as WCO.
  const bool busy = state_ == MachineState::kRun || state_ == MachineState::kJog ||
                    state_ == MachineState::kHome || state_ == MachineState::kHold;
  bool wco_now = false;
  if (wco_changed_ || wco_counter_ <= 0) {
    wco_now = true;
    wco_changed_ = false;
    wco_counter_ = busy ? 29 : 9;
  } else {
    --wco_counter_;
  }
  if (wco_now) {
    s += "|WCO:";
    for (int a = 0; a < axes_; ++a) {
      if (a) s += ",";
      s += fmt(a, wco[a]);
    }
  } else if (overrides_changed_ || ov_counter_ <= 0) {
    overrides_changed_ = false;
    ov_counter_ = busy ? 19 : 9;
    s += "|Ov:" + std::to_string(feed_override_) + "," + std::to_string(rapid_override_) + "," +
         std::to_string(spindle_override_);
    std::string acc;
    if (spindle_ == 3) acc += "S";
    if (spindle_ == 4) acc += "C";
    if (flood_) acc += "F";
    if (mist_) acc += "M";
    if (!acc.empty()) s += "|A:" + acc;
  } else {
    --ov_counter_;
  }
  Emit(s + ">");
}

void GrblMachine::PrintSettings() {
  for (const auto& [id, value] : settings_) {
    Emit("$" + std::to_string(id) + "=" + (IsIntegerSetting(id) ? Fixed(value, 0)
                                           : (id == 30 || id == 31) ? Fixed(value, 0)
                                                                    : Fixed(value, 3)));
  }
}

void GrblMachine::PrintParameters() {
  auto list = [&](const gcode::AxisValues& v) {
    std::string s;
    for (int a = 0; a < axes_; ++a) s += (a ? "," : "") + Fixed(v[a], 3);
    return s;
  };
  // The interpreter keeps offsets private; print what it exposes: the active system and G92.
  const gcode::AxisValues zero{};
  const gcode::AxisValues wco = interpreter_.WorkOffset();
  for (int k = 0; k < 6; ++k) Emit("[G" + std::to_string(54 + k) + ":" + list(k == 0 ? wco : zero) + "]");
  Emit("[G28:" + list(zero) + "]");
  Emit("[G30:" + list(zero) + "]");
  Emit("[G92:" + list(zero) + "]");
  Emit("[TLO:0.000]");
  Emit("[PRB:" + list(zero) + ":0]");
}

void GrblMachine::ExecuteSetting(const std::string& line) {
  // "$<id>=<value>"
  const size_t eq = line.find('=');
  char* end = nullptr;
  const std::string id_text = line.substr(1, eq == std::string::npos ? std::string::npos : eq - 1);
  const long id = std::strtol(id_text.c_str(), &end, 10);
  if (id_text.empty() || *end != '\0') {
    SendError(2);
    return;
  }
  if (eq == std::string::npos) {
    SendError(3);
    return;
  }
  const std::string value_text = line.substr(eq + 1);
  const double value = std::strtod(value_text.c_str(), &end);
  if (value_text.empty() || *end != '\0' || !std::isfinite(value)) {
    SendError(2);
    return;
  }
  if (value < 0.0) {
    SendError(4);
    return;
  }
  if (id > 255) {
    SendError(3);
    return;
  }
  const bool axis_setting = id >= 100 && id < 140 && (id % 10) < axes_;
  if (settings_.count(static_cast<int>(id)) == 0 && !axis_setting) {
    SendError(3);
    return;
  }
  if (id == 0 && value < 3) {
    SendError(6);
    return;
  }
  if (id == 20 && value != 0.0 && Setting(22) == 0.0) {
    SendError(10);
    return;
  }
  // GRBL stores the integer settings in one byte.
  settings_[static_cast<int>(id)] =
      IsIntegerSetting(static_cast<int>(id)) ? std::fmod(std::trunc(std::min(value, 1e9)), 256.0) : value;
  if (axis_setting) {
    MachineAxis& axis = options_.axes[id % 10];
    if (id / 10 == 11) axis.max_rate = std::max(value, 1e-3);
    if (id / 10 == 12) axis.acceleration = std::max(value, 1e-3);
    if (id / 10 == 13) axis.min = axis.max - value;
    if (id / 10 == 10) axis.steps_per_unit = value;
  }
  if (id == 23) {
    const int mask = static_cast<int>(Setting(23));
    for (int a = 0; a < axes_; ++a) options_.axes[a].homing_positive = ((mask >> a) & 1) == 0;
  }
  interpreter_.set_setup(InterpreterSetup());
  SendOk();
}

void GrblMachine::ExecuteSystem(const std::string& line) {
  const std::string rest = line.substr(1);
  if (rest.empty()) {
    Emit("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]");
    SendOk();
    return;
  }
  if (rest[0] == 'J') {
    if (state_ != MachineState::kIdle && state_ != MachineState::kJog) {
      SendError(8);
      return;
    }
    if (rest.size() < 2 || rest[1] != '=') {
      SendError(3);
      return;
    }
    auto result = interpreter_.ExecuteJog(rest.substr(2));
    if (std::holds_alternative<gcode::GcodeError>(result)) {
      SendError(std::get<gcode::GcodeError>(result).grbl_code);
      return;
    }
    gcode::Execution ex = std::get<gcode::Execution>(result);
    // The interpreter advanced its position; jogs do not change the parser's position in GRBL
    // until executed, but it syncs afterwards, so the same end position is right.
    StartPending(line, std::move(ex), true);
    return;
  }
  if (rest == "$" || rest == "G" || rest == "C" || rest == "X") {
    if (rest == "$") {
      if (state_ == MachineState::kRun || state_ == MachineState::kHold) {
        SendError(8);
        return;
      }
      PrintSettings();
    } else if (rest == "G") {
      Emit("[GC:" + interpreter_.ParserStateText() + "]");
    } else if (rest == "C") {
      if (check_mode_) {
        Emit("[MSG:Disabled]");
        SendOk();
        reset_requested_ = true;  // GRBL resets after leaving check mode
        return;
      }
      if (state_ != MachineState::kIdle) {
        SendError(8);
        return;
      }
      check_mode_ = true;
      state_ = MachineState::kCheck;
      Emit("[MSG:Enabled]");
    } else if (rest == "X") {
      if (state_ == MachineState::kAlarm) {
        Emit("[MSG:Caution: Unlocked]");
        state_ = MachineState::kIdle;
      }
    }
    SendOk();
    return;
  }
  if (rest.size() >= 2 && (rest[0] == '$' || rest[0] == 'G' || rest[0] == 'C' || rest[0] == 'X') &&
      rest.find('=') == std::string::npos && !(rest[0] >= '0' && rest[0] <= '9')) {
    SendError(3);
    return;
  }
  if (!(state_ == MachineState::kIdle || state_ == MachineState::kAlarm)) {
    SendError(8);
    return;
  }
  if (rest == "#") {
    PrintParameters();
    SendOk();
    return;
  }
  if (rest == "H") {
    if (Setting(22) == 0.0) {
      SendError(5);
      return;
    }
    StartHoming();
    return;
  }
  if (rest == "SLP") {
    Emit("[MSG:Sleeping]");
    state_ = MachineState::kSleep;
    SendOk();
    return;
  }
  if (rest == "I") {
    Emit("[VER:" + options_.version + "." + options_.build_date + ":]");
    if (options_.flavour == GrblFlavour::kGrbl) {
      Emit("[OPT:VM," + std::to_string(options_.planner_blocks - 1) + "," +
           std::to_string(options_.rx_buffer_bytes) + "]");
    } else {
      Emit("[OPT:VNMSL," + std::to_string(options_.planner_blocks - 1) + "," +
           std::to_string(options_.rx_buffer_bytes) + "," + std::to_string(axes_) + ",0]");
    }
    SendOk();
    return;
  }
  if (rest == "N") {
    Emit("$N0=");
    Emit("$N1=");
    SendOk();
    return;
  }
  if (rest.rfind("RST=", 0) == 0) {
    Emit("[MSG:Restoring defaults]");
    SendOk();
    return;
  }
  if (rest[0] >= '0' && rest[0] <= '9') {
    ExecuteSetting(line);
    return;
  }
  SendError(3);
}

void GrblMachine::StartHoming() {
  state_ = MachineState::kHome;
  homing_groups_.clear();
  std::vector<int> z_group;
  std::vector<int> rest;
  for (int a = 0; a < axes_; ++a) {
    if (!options_.axes[a].has_switches) continue;
    if (options_.flavour == GrblFlavour::kGrbl && a == 2) {
      z_group.push_back(a);
    } else {
      rest.push_back(a);
    }
  }
  if (!z_group.empty()) homing_groups_.push_back(z_group);  // GRBL homes Z first, then X and Y
  if (!rest.empty()) homing_groups_.push_back(rest);
  homing_group_index_ = 0;
  homing_phase_ = homing_groups_.empty() ? HomingPhase::kDone : HomingPhase::kSeek;
  homing_phase_travel_ = 0.0;
  homing_pause_ = 0.0;
  if (homing_groups_.empty()) {
    homed_ = true;
    state_ = MachineState::kIdle;
    SendOk();
  }
}

void GrblMachine::StepHoming(double dt) {
  if (homing_pause_ > 0.0) {
    homing_pause_ -= dt;
    return;
  }
  const std::vector<int>& group = homing_groups_[homing_group_index_];
  const double pulloff = Setting(27);
  const double seek = Setting(25) / 60.0;
  const double locate = Setting(24) / 60.0;
  auto pressed = [&](int a) {
    const double p = machine_pos_[a] - offset_[a];
    const MachineAxis& axis = options_.axes[a];
    if (forced_switch_[a] != 0) return true;
    const double at = axis.homing_positive ? axis.max + kSwitchEpsilon : axis.min - kSwitchEpsilon;
    if (axis.homing_positive ? p < at - 1e-9 : p > at + 1e-9) return false;
    machine_pos_[a] = at + offset_[a];  // the switch stops the carriage where it closes
    return true;
  };
  auto move = [&](int a, double distance) { machine_pos_[a] += distance; };
  const double debounce = Setting(26) / 1000.0;
  switch (homing_phase_) {
    case HomingPhase::kSeek:
    case HomingPhase::kLocate: {
      const double rate = homing_phase_ == HomingPhase::kSeek ? seek : locate;
      const double step = rate * dt;
      bool all_pressed = true;
      double max_search = 0.0;
      for (int a : group) {
        const MachineAxis& axis = options_.axes[a];
        max_search = std::max(max_search, homing_phase_ == HomingPhase::kSeek
                                              ? 1.5 * (axis.max - axis.min)
                                              : 5.0 * pulloff);
        if (pressed(a)) continue;
        all_pressed = false;
        move(a, axis.homing_positive ? step : -step);
      }
      speed_ = all_pressed ? 0.0 : rate;
      homing_phase_travel_ += step;
      if (all_pressed) {
        homing_phase_ = homing_phase_ == HomingPhase::kSeek ? HomingPhase::kPulloff : HomingPhase::kFinalPulloff;
        homing_phase_travel_ = 0.0;
        homing_pause_ = debounce;
      } else if (homing_phase_travel_ > max_search) {
        Alarm(9, false);
      }
      break;
    }
    case HomingPhase::kPulloff:
    case HomingPhase::kFinalPulloff: {
      const double rate = homing_phase_ == HomingPhase::kPulloff ? seek : locate;
      const double step = std::min(rate * dt, pulloff - homing_phase_travel_);
      for (int a : group) move(a, options_.axes[a].homing_positive ? -step : step);
      homing_phase_travel_ += step;
      speed_ = rate;
      if (homing_phase_travel_ >= pulloff - 1e-12) {
        for (int a : group) {
          if (pressed(a)) {
            Alarm(8, false);  // the pull-off did not clear the switch
            return;
          }
        }
        if (homing_phase_ == HomingPhase::kPulloff) {
          homing_phase_ = HomingPhase::kLocate;
          homing_phase_travel_ = 0.0;
          homing_pause_ = debounce;
          break;
        }
        // Group homed: machine position is the switch end minus the pull-off.
        for (int a : group) {
          const MachineAxis& axis = options_.axes[a];
          const double physical = machine_pos_[a] - offset_[a];
          const double home = axis.homing_positive ? axis.max - pulloff : axis.min + pulloff;
          offset_[a] = home - physical;  // the switch now sits at the travel end
          machine_pos_[a] = home;
        }
        speed_ = 0.0;
        ++homing_group_index_;
        homing_phase_travel_ = 0.0;
        if (homing_group_index_ >= homing_groups_.size()) {
          homing_phase_ = HomingPhase::kDone;
          homed_ = true;
          state_ = MachineState::kIdle;
          wco_changed_ = true;
          interpreter_.SetPosition(machine_pos_);
          switch_was_pressed_.fill(false);
          SendOk();
        } else {
          homing_phase_ = HomingPhase::kSeek;
          homing_pause_ = debounce;
        }
      }
      break;
    }
    case HomingPhase::kDone:
      break;
  }
}

void GrblMachine::ProcessLines() {
  if (critical_ || state_ == MachineState::kHome || state_ == MachineState::kSleep) return;
  // A hold (feed hold, jog cancel, M0) suspends GRBL's main loop: lines wait in the RX buffer.
  if (holding_) return;
  while (true) {
    if (pending_) {
      if (!ContinuePending()) return;
      pending_.reset();
    }
    std::string line;
    bool overflow = false;
    if (!ReadLine(&line, &overflow)) return;
    ExecuteLine(line, overflow);
    if (critical_ || state_ == MachineState::kHome) return;
  }
}

void GrblMachine::Advance(double dt_s) {
  // In chunks of at most 2 ms of simulated time, so dwells, line answers and output events are
  // timed to that resolution whatever the time scale.
  constexpr double kChunk = 0.002;
  while (dt_s > 1e-12) {
    const double chunk = std::min(dt_s, kChunk);
    AdvanceChunk(chunk);
    dt_s -= chunk;
  }
}

void GrblMachine::AdvanceChunk(double dt_s) {
  time_s_ += dt_s;
  // Real-time requests, in GRBL's priority order.
  if (reset_requested_) {
    reset_requested_ = false;
    if (state_ == MachineState::kHome) {
      Emit("ALARM:6");
      reset_to_alarm_ = true;
      homed_ = false;
    } else if ((state_ == MachineState::kRun || state_ == MachineState::kJog ||
                (holding_ && !hold_complete_)) && !critical_) {
      Emit("ALARM:3");  // reset while in motion: position may be lost
      reset_to_alarm_ = true;
      homed_ = false;
    }
    speed_ = 0.0;
    Reset(false);
    return;
  }
  if (critical_) return;  // waiting for a reset: nothing else, not even status reports
  if (status_requested_ && state_ != MachineState::kHome) {
    status_requested_ = false;
    ReportStatus();
  }
  if (jog_cancel_requested_) {
    jog_cancel_requested_ = false;
    if (state_ == MachineState::kJog && !jog_cancel_) {
      jog_cancel_ = true;
      holding_ = true;
      hold_complete_ = false;
    }
  }
  if (feed_hold_requested_ || door_requested_) {
    const bool door = door_requested_;
    feed_hold_requested_ = door_requested_ = false;
    if (state_ == MachineState::kJog) {
      if (!jog_cancel_) {
        jog_cancel_ = true;  // any hold cancels a jog
        holding_ = true;
        hold_complete_ = false;
      }
    } else if (state_ == MachineState::kRun) {
      holding_ = true;
      hold_complete_ = false;
      state_ = door ? MachineState::kDoor : MachineState::kHold;
      substate_ = door ? 2 : 1;
    } else if (state_ == MachineState::kIdle) {
      // GRBL: a feed hold in idle enters a completed hold (cycle start leaves it).
      holding_ = true;
      hold_complete_ = true;
      state_ = door ? MachineState::kDoor : MachineState::kHold;
      substate_ = 0;
    }
  }
  if (cycle_start_requested_) {
    cycle_start_requested_ = false;
    if ((state_ == MachineState::kHold || state_ == MachineState::kDoor) && hold_complete_) {
      holding_ = hold_complete_ = program_pause_ = false;
      substate_ = -1;
      state_ = planner_.empty() ? MachineState::kIdle : MachineState::kRun;
      Replan();
    }
  }

  if (state_ == MachineState::kHome) {
    // Homing runs in small steps so the switches are found precisely.
    double left = dt_s;
    while (left > 1e-12 && state_ == MachineState::kHome) {
      const double step = std::min(left, kMinSubstep);
      StepHoming(step);
      left -= step;
    }
    if (state_ != MachineState::kHome && status_requested_) {
      status_requested_ = false;  // a `?` received during homing is answered afterwards
      ReportStatus();
    }
    return;
  }

  ProcessLines();
  if (critical_) return;

  // Dwell of the pending line (paused by a feed hold).
  if (pending_ && pending_->outputs_done && pending_->dwell_left > 0.0 && !holding_) {
    pending_->dwell_left -= dt_s;
    if (pending_->dwell_left <= 0.0) {
      pending_->dwell_left = 0.0;
      ProcessLines();
    }
  }

  // Motion.
  if (!planner_.empty() && !check_mode_) {
    if (state_ == MachineState::kIdle) state_ = planner_[0].jog ? MachineState::kJog : MachineState::kRun;
    double left = dt_s;
    while (left > 1e-12 && !planner_.empty() && state_ != MachineState::kAlarm) {
      const double step = std::min(left, kMinSubstep);
      StepMotion(step);
      left -= step;
      if (holding_ && speed_ <= 0.0 && !hold_complete_) {
        FinishMotionStop();
        break;
      }
      if (hold_complete_) break;
    }
    ProcessLines();  // room in the planner may unblock the next line
  } else if (holding_ && !hold_complete_) {
    FinishMotionStop();  // the hold began with nothing left to run
  }
  if (planner_.empty() && !holding_ && speed_ <= 1e-9 &&
      (state_ == MachineState::kRun || state_ == MachineState::kJog)) {
    state_ = MachineState::kIdle;
    speed_ = 0.0;
  }
  if (!critical_ && state_ != MachineState::kAlarm) CheckSwitches();
}

}  // namespace anthesis::robot::sim
