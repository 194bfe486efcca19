#include "robot/grbl_client.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "robot/frame.h"
#include "robot/serial_port.h"

namespace anthesis::robot {

using grbl::CompletedLine;
using grbl::LineOutcome;
using grbl::MachineState;
using grbl::MessageKind;

namespace {

constexpr uint64_t kJogOwner = ~uint64_t{0};       // continuous-jog increments
constexpr uint64_t kInternalOwner = ~uint64_t{0} - 1;  // the client's own queries ($I)
constexpr size_t kMaxMessages = 100;
constexpr int64_t kUs = 1000;
constexpr int kJogDecimals = 4;  // jog distances as sent (0.1 um)

// Where a jog along one axis may end, going from `from` towards `target`: inside the soft limits
// by `margin`, and never backwards (a start already within the margin, e.g. after a move to the
// limit itself, is not pushed back: the jog just holds there).
double ClampJogTarget(double from, double target, const AxisProfile& axis, double margin) {
  return std::clamp(target, std::min(axis.min + margin, from), std::max(axis.max - margin, from));
}

// The distance GRBL reads from FormatNumber(step, kJogDecimals): the client adds up these, not
// the unrounded steps, so its idea of where the jog ends does not drift from the machine's.
double AsSent(double step) { return std::strtod(grbl::FormatNumber(step, kJogDecimals).c_str(), nullptr); }

std::string Trim(const std::string& s, size_t n = 60) {
  std::string out = s.substr(0, n);
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7F) c = '?';
  }
  return out;
}

bool IsMotionState(MachineState s) {
  return s == MachineState::kRun || s == MachineState::kJog || s == MachineState::kHome ||
         s == MachineState::kHold;
}

// "1.1h.20190825" -> major, minor.
bool ParseVersion(const std::string& text, int* major, int* minor) {
  char* end = nullptr;
  const long a = std::strtol(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '.') return false;
  const char* rest = end + 1;
  const long b = std::strtol(rest, &end, 10);
  if (end == rest) return false;
  *major = static_cast<int>(a);
  *minor = static_cast<int>(b);
  return true;
}

}  // namespace

const char* LinkStateName(LinkState state) {
  switch (state) {
    case LinkState::kConnecting: return "connecting";
    case LinkState::kReady: return "ready";
    case LinkState::kUnresponsive: return "unresponsive";
    case LinkState::kLost: return "lost";
    case LinkState::kFailed: return "failed";
    case LinkState::kClosed: return "closed";
  }
  return "unknown";
}

const char* ProgramStateName(ProgramState state) {
  switch (state) {
    case ProgramState::kQueued: return "queued";
    case ProgramState::kRunning: return "running";
    case ProgramState::kDone: return "done";
    case ProgramState::kFailed: return "failed";
    case ProgramState::kInterrupted: return "interrupted";
    case ProgramState::kCancelled: return "cancelled";
  }
  return "unknown";
}

std::string CommandResult::Describe() const {
  if (ok) return "ok";
  if (error_code != 0) return "error:" + std::to_string(error_code) + " (" + error_text + ")";
  return failure.message.empty() ? std::string(grbl::LineOutcomeName(outcome)) : failure.message;
}

Expected<GrblSettings> ParseSettings(const CommandResult& result) {
  if (!result.ok) return MakeError(ErrorCode::kFailedPrecondition, "settings not read: " + result.Describe());
  GrblSettings settings;
  for (const auto& line : result.lines) {
    const grbl::Message m = grbl::ParseLine(line);
    if (m.kind == MessageKind::kSetting) settings[m.setting_id] = m.text;
  }
  if (settings.empty()) return MakeError(ErrorCode::kParseError, "the controller printed no $N=value settings");
  return settings;
}

GrblClientOptions GrblClientOptions::FromProfile(const ControllerProfile& profile, const std::string& port,
                                                 int baud) {
  GrblClientOptions o;
  o.port = port.empty() ? profile.port : port;
  o.baud = baud > 0 ? baud : profile.baud;
  o.axes = profile.axes;
  o.soft_limits = profile.soft_limits;
  o.require_homing = profile.homing.required;
  o.rx_buffer_bytes = profile.rx_buffer_bytes;
  o.max_line_length = profile.flavour == GrblFlavour::kGrbl ? 79 : 255;
  o.status_poll_hz = profile.status_poll_hz;
  o.response_timeout_ms = static_cast<int>(profile.response_timeout_s * 1000.0);
  o.homing_timeout_ms = static_cast<int>(profile.homing.timeout_s * 1000.0);
  o.jog = profile.jog;
  return o;
}

Status GrblClientOptions::Validate() const {
  if (port.empty()) return MakeError(ErrorCode::kInvalidArgument, "no port given (--port)");
  if (baud < 50) return MakeError(ErrorCode::kInvalidArgument, "bad baud rate " + std::to_string(baud));
  if (rx_buffer_bytes < 16) return MakeError(ErrorCode::kInvalidArgument, "RX buffer too small");
  if (!(status_poll_hz > 0.0 && status_poll_hz <= 100.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "status poll rate must be in (0, 100] Hz");
  }
  if (connect_timeout_ms <= 0 || response_timeout_ms <= 0 || homing_timeout_ms <= 0) {
    return MakeError(ErrorCode::kInvalidArgument, "timeouts must be positive");
  }
  if (jog_queue_depth < 2 || jog_queue_depth > 15) {
    return MakeError(ErrorCode::kInvalidArgument, "jog queue depth must be in 2..15");
  }
  if (!(jog_limit_margin >= 0.0 && jog_limit_margin <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "jog limit margin must be in [0, 1] axis units");
  }
  if (poll_interval_ms < 1 || poll_interval_ms > 20) {
    return MakeError(ErrorCode::kInvalidArgument, "poll interval must be in 1..20 ms");
  }
  for (const auto& a : axes) {
    if (GrblAxisIndex(a.letter) < 0) return MakeError(ErrorCode::kInvalidArgument, "bad axis letter");
    if (soft_limits && !(a.max >= a.min)) {
      return MakeError(ErrorCode::kInvalidArgument, std::string("axis ") + a.letter + " has no valid soft limits");
    }
  }
  return Status::Ok();
}

struct GrblClient::Pending {
  std::promise<CommandResult> promise;
  CommandResult result;
  int64_t deadline_us = -1;
  int timeout_ms = -1;
  bool resolved = false;
  bool homing = false;
  bool unlock = false;
  bool check_mode_off = false;
};

struct GrblClient::Program {
  ProgramStatus status;
  std::vector<std::string> lines;
  std::vector<bool> synchronising;
  StreamOptions options;
  bool any_error = false;
};

GrblClient::GrblClient(GrblClientOptions options)
    : options_(std::move(options)), stream_(options_.rx_buffer_bytes), planned_(InterpreterSetup()) {
  snapshot_.rx_buffer_bytes = options_.rx_buffer_bytes;
}

gcode::AxisSetup GrblClient::InterpreterSetup() const {
  gcode::AxisSetup s;
  int count = 3;
  for (const auto& a : options_.axes) count = std::max(count, GrblAxisIndex(a.letter) + 1);
  s.axis_count = count;
  for (int i = 0; i < gcode::kMaxAxes; ++i) {
    // Undeclared axes: no travel at all, so any motion on them is refused.
    s.travel_min[i] = 0.0;
    s.travel_max[i] = 0.0;
    s.max_rate[i] = 1000.0;
  }
  for (const auto& a : options_.axes) {
    const int i = GrblAxisIndex(a.letter);
    s.rotary[i] = a.units == AxisUnits::kDegrees;
    s.travel_min[i] = a.min;
    s.travel_max[i] = a.max;
    s.max_rate[i] = a.max_rate > 0 ? a.max_rate : 1000.0;
  }
  s.soft_limits = options_.soft_limits;
  s.parse.axis_count = count;
  s.parse.allow_aux_outputs = true;  // grblHAL/FluidNC; plain GRBL answers error:20 itself
  return s;
}

Expected<std::unique_ptr<GrblClient>> GrblClient::Open(GrblClientOptions options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  SerialOptions serial;
  serial.baud = options.baud;
  auto transport = OpenSerialPort(options.port, serial);
  if (!transport.ok()) return transport.error();
  return OpenWith(std::move(options), std::move(transport).value());
}

Expected<std::unique_ptr<GrblClient>> GrblClient::OpenWith(GrblClientOptions options,
                                                           std::unique_ptr<Transport> transport) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<GrblClient> client(new GrblClient(std::move(options)));
  client->transport_ = std::move(transport);
  {
    std::lock_guard lock(client->mutex_);
    client->StartConnecting();
  }
  client->thread_ = std::thread([c = client.get()] { c->Run(); });
  client->jog_watchdog_ = std::thread([c = client.get()] { c->WatchJog(); });
  return client;
}

GrblClient::~GrblClient() { Close(); }

void GrblClient::Close() {
  {
    std::lock_guard lock(mutex_);
    if (stop_) return;
    if (jog_active_) {
      // Never leave a jog running behind a closed port.
      jog_active_ = false;
      realtime_.push_front(grbl::realtime::kJogCancel);
    }
  }
  // Let the loop flush the real-time bytes, then stop it.
  for (int i = 0; i < 20; ++i) {
    {
      std::lock_guard lock(mutex_);
      if (realtime_.empty() || !transport_) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  stop_ = true;
  jog_watch_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (jog_watchdog_.joinable()) jog_watchdog_.join();
  std::lock_guard lock(mutex_);
  for (const auto& done : stream_.DropAll()) FinishLine(done);
  {
    std::lock_guard transport_lock(transport_mutex_);
    transport_.reset();
  }
  snapshot_.link = LinkState::kClosed;
  snapshot_.link_message = "closed";
  changed_.notify_all();
}

void GrblClient::SetMessageCallback(MessageCallback callback) {
  std::lock_guard lock(mutex_);
  callback_ = std::move(callback);
}

MachineSnapshot GrblClient::Snapshot() const {
  std::lock_guard lock(mutex_);
  MachineSnapshot s = snapshot_;
  s.lines_in_flight = stream_.in_flight_count();
  s.bytes_in_flight = stream_.in_flight_bytes();
  s.lines_queued = stream_.queued_count();
  s.max_bytes_in_flight = stream_.max_in_flight_bytes();
  s.rx_buffer_bytes = static_cast<int>(stream_.rx_buffer_bytes());
  s.jogging = jog_active_;
  s.jog_stopping = jog_cancelling_ || jog_cancel_writing_.load() ||
                   std::find(realtime_.begin(), realtime_.end(), grbl::realtime::kJogCancel) != realtime_.end();
  s.position_settling = resync_pending_;
  s.last_jog_cancel_sent_us = last_jog_cancel_sent_us_.load();
  s.jog_cancels_sent = jog_cancels_sent_.load();
  return s;
}

Status GrblClient::WaitReady(int timeout_ms) {
  std::unique_lock lock(mutex_);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  changed_.wait_until(lock, deadline, [&] { return snapshot_.link != LinkState::kConnecting; });
  if (snapshot_.link == LinkState::kReady) {
    // And the first report after it, so the snapshot (and the planned position) is current.
    const bool current = changed_.wait_until(lock, deadline, [&] {
      return snapshot_.link != LinkState::kReady || (snapshot_.status_reports > 0 && !resync_pending_) ||
             snapshot_.reset_required;
    });
    if (snapshot_.link == LinkState::kReady && current) return Status::Ok();
    if (snapshot_.link == LinkState::kReady) {
      return MakeError(ErrorCode::kTimeout, options_.port + ": connected but no status report within " +
                                                std::to_string(timeout_ms) + " ms");
    }
  }
  if (snapshot_.link == LinkState::kConnecting) {
    return MakeError(ErrorCode::kTimeout, options_.port + ": no banner or version answer within " +
                                              std::to_string(timeout_ms) + " ms");
  }
  return MakeError(snapshot_.link == LinkState::kFailed ? ErrorCode::kUnsupported : ErrorCode::kIoError,
                   options_.port + ": " + snapshot_.link_message);
}

Status GrblClient::WaitIdle(int timeout_ms) {
  std::unique_lock lock(mutex_);
  const uint64_t reports_at_start = snapshot_.status_reports;
  const bool done = changed_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
    return snapshot_.link != LinkState::kReady ||
           (stream_.idle() && !jog_active_ && snapshot_.status_reports > reports_at_start + 1 &&
            snapshot_.state == MachineState::kIdle);
  });
  if (snapshot_.link != LinkState::kReady) return MakeError(ErrorCode::kIoError, snapshot_.link_message);
  if (!done) {
    return MakeError(ErrorCode::kTimeout, "machine not idle after " + std::to_string(timeout_ms) +
                                              " ms (state " + snapshot_.state_text + ")");
  }
  return Status::Ok();
}

void GrblClient::AddMessage(const std::string& text) {
  snapshot_.messages.push_back(text);
  if (snapshot_.messages.size() > kMaxMessages) {
    snapshot_.messages.erase(snapshot_.messages.begin(),
                             snapshot_.messages.begin() + (snapshot_.messages.size() - kMaxMessages));
  }
}

void GrblClient::StartConnecting() {
  snapshot_.link = LinkState::kConnecting;
  snapshot_.link_message = "waiting for the controller on " + options_.port;
  snapshot_.homed = false;
  snapshot_.position_trusted = false;
  snapshot_.reset_required = false;
  snapshot_.alarm = 0;
  snapshot_.state = MachineState::kUnknown;
  snapshot_.state_text.clear();
  assembler_.Clear();
  stream_.set_rx_buffer_bytes(static_cast<size_t>(options_.rx_buffer_bytes));
  version_asked_ = false;
  reset_expected_ = false;
  connect_reset_sent_ = false;
  connect_started_us_ = NowUs();
  last_rx_us_ = connect_started_us_;
  last_query_us_ = 0;
  realtime_.push_back(grbl::realtime::kStatusQuery);
  planned_ = gcode::Interpreter(InterpreterSetup());
  resync_pending_ = true;
  changed_.notify_all();
}

CommandFuture GrblClient::Refuse(ErrorCode code, const std::string& message) {
  std::promise<CommandResult> promise;
  CommandResult r;
  r.failure = MakeError(code, message);
  r.outcome = LineOutcome::kNotSent;
  promise.set_value(r);
  return promise.get_future().share();
}

CommandFuture GrblClient::Enqueue(const std::string& prepared, int timeout_ms, uint64_t program, int64_t index) {
  grbl::StreamLine line;
  line.text = prepared;
  line.exclusive = grbl::NeedsExclusiveSend(prepared);
  line.synchronising = grbl::IsSynchronising(prepared);
  line.owner = program;
  line.index = index;
  auto id = stream_.Enqueue(line);
  if (!id.ok()) return Refuse(id.error().code, id.error().message);
  auto pending = std::make_shared<Pending>();
  pending->result.sent = prepared;
  pending->deadline_us = timeout_ms > 0 ? NowUs() + static_cast<int64_t>(timeout_ms) * kUs : -1;
  pending->timeout_ms = timeout_ms;
  pending->homing = prepared == "$H";
  pending->unlock = prepared == "$X";
  pending->check_mode_off = prepared == "$C" && snapshot_.check_mode;
  CommandFuture future = pending->promise.get_future().share();
  pending_[*id] = pending;
  return future;
}

Status GrblClient::CheckMotionAllowed() const {
  if (snapshot_.link != LinkState::kReady) {
    return MakeError(ErrorCode::kFailedPrecondition, "not connected (" + snapshot_.link_message + ")");
  }
  if (snapshot_.reset_required) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "the controller waits for a reset after ALARM:" + std::to_string(snapshot_.alarm));
  }
  if (snapshot_.state == MachineState::kAlarm) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "controller in alarm" +
                         (snapshot_.alarm ? " (ALARM:" + std::to_string(snapshot_.alarm) + ": " +
                                                snapshot_.alarm_text + ")"
                                          : std::string(" (locked)")) +
                         ": home or unlock first");
  }
  if (resync_pending_) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "machine position settling after a stop or reset (next status report)");
  }
  if (options_.require_homing && !snapshot_.position_trusted) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "not homed in this connection: run home first (or trust the position explicitly)");
  }
  return Status::Ok();
}

std::vector<double> GrblClient::CurrentPosition() const {
  // The position the next line starts from: the end of everything queued.
  std::vector<double> p(planned_.setup().axis_count);
  for (size_t i = 0; i < p.size(); ++i) p[i] = planned_.position()[i];
  return p;
}

CommandFuture GrblClient::Send(const std::string& line) {
  std::lock_guard lock(mutex_);
  if (snapshot_.link != LinkState::kReady) {
    return Refuse(ErrorCode::kFailedPrecondition, "not connected (" + snapshot_.link_message + ")");
  }
  auto prepared = grbl::PrepareLine(line, options_.max_line_length);
  if (!prepared.ok()) return Refuse(prepared.error().code, "refused before sending: " + prepared.error().message);
  const std::string& text = prepared->text;
  if (snapshot_.reset_required && text != "$$" && text != "$#" && text != "$G" && text != "$I") {
    return Refuse(ErrorCode::kFailedPrecondition, "refused: the controller waits for a reset (ALARM:" +
                                                      std::to_string(snapshot_.alarm) + ")");
  }
  int timeout = -1;
  if (!text.empty() && text[0] == '$') {
    if (text.rfind("$J=", 0) == 0) {
      const Status allowed = CheckMotionAllowed();
      if (!allowed.ok()) return Refuse(allowed.error().code, "refused: " + allowed.error().message);
      gcode::Interpreter trial = planned_;
      auto result = trial.ExecuteJog(text.substr(3));
      if (std::holds_alternative<gcode::GcodeError>(result)) {
        const auto& e = std::get<gcode::GcodeError>(result);
        return Refuse(ErrorCode::kInvalidArgument, "refused before sending: " + e.message +
                                                       " (GRBL would answer error:" +
                                                       std::to_string(e.grbl_code) + ")");
      }
      planned_ = trial;
    } else if (text == "$H") {
      timeout = options_.homing_timeout_ms;
    } else {
      timeout = options_.response_timeout_ms;
    }
    return Enqueue(text, timeout);
  }
  // G-code: predict what it does; refuse what would leave the soft limits.
  if (!text.empty()) {
    auto parsed = gcode::ParseBlock(text, planned_.setup().parse);
    if (std::holds_alternative<gcode::GcodeError>(parsed)) {
      const auto& e = std::get<gcode::GcodeError>(parsed);
      return Refuse(ErrorCode::kInvalidArgument, "refused before sending: " + e.message +
                                                     " (GRBL would answer error:" +
                                                     std::to_string(e.grbl_code) + ")");
    }
    gcode::Interpreter trial = planned_;
    auto result = trial.Execute(std::get<gcode::Block>(parsed));
    if (std::holds_alternative<gcode::GcodeError>(result)) {
      const auto& e = std::get<gcode::GcodeError>(result);
      if (e.grbl_code == -2) return Refuse(ErrorCode::kUnreachable, "refused before sending: soft limit: " + e.message);
      return Refuse(ErrorCode::kInvalidArgument, "refused before sending: " + e.message +
                                                     " (GRBL would answer error:" +
                                                     std::to_string(e.grbl_code) + ")");
    }
    if (!std::get<gcode::Execution>(result).segments.empty()) {
      const Status allowed = CheckMotionAllowed();
      if (!allowed.ok()) return Refuse(allowed.error().code, "refused: " + allowed.error().message);
    }
    planned_ = trial;
  }
  return Enqueue(text, timeout);
}

CommandFuture GrblClient::Home() { return Send("$H"); }
CommandFuture GrblClient::Unlock() { return Send("$X"); }
CommandFuture GrblClient::ReadSettings() { return Send("$$"); }
CommandFuture GrblClient::ReadParameters() { return Send("$#"); }
CommandFuture GrblClient::ReadParserState() { return Send("$G"); }
CommandFuture GrblClient::ReadBuildInfo() { return Send("$I"); }

CommandFuture GrblClient::WriteSetting(int id, double value) {
  if (id < 0 || id > 255 || !std::isfinite(value)) {
    std::lock_guard lock(mutex_);
    return Refuse(ErrorCode::kInvalidArgument, "bad setting $" + std::to_string(id));
  }
  return Send("$" + std::to_string(id) + "=" + grbl::FormatNumber(value, 3));
}

CommandFuture GrblClient::SetCheckMode(bool enabled) {
  {
    std::lock_guard lock(mutex_);
    if (snapshot_.check_mode == enabled) {
      std::promise<CommandResult> p;
      CommandResult r;
      r.ok = true;
      r.outcome = LineOutcome::kOk;
      p.set_value(r);
      return p.get_future().share();
    }
  }
  return Send("$C");
}

CommandFuture GrblClient::MoveTo(const std::map<char, double>& target, double feed) {
  std::string line = feed > 0.0 ? "G21G53G1" : "G21G53G0";
  {
    std::lock_guard lock(mutex_);
    if (target.empty()) return Refuse(ErrorCode::kInvalidArgument, "move without any axis");
    for (const auto& [letter, value] : target) {
      if (!std::isfinite(value)) return Refuse(ErrorCode::kInvalidArgument, std::string("axis ") + letter + " target is not a number");
      bool declared = false;
      for (const auto& a : options_.axes) declared = declared || a.letter == letter;
      if (!declared) return Refuse(ErrorCode::kInvalidArgument, std::string("no axis ") + letter + " on this controller");
    }
    if (!(feed >= 0.0) || !std::isfinite(feed)) return Refuse(ErrorCode::kInvalidArgument, "bad feed rate");
  }
  for (const auto& [letter, value] : target) line += letter + grbl::FormatNumber(value, 3);
  if (feed > 0.0) line += "F" + grbl::FormatNumber(feed, 1);
  return Send(line);
}

CommandFuture GrblClient::JogStep(const std::map<char, double>& delta, double feed) {
  std::string line = "$J=G91G21";
  {
    std::lock_guard lock(mutex_);
    const Status allowed = CheckMotionAllowed();
    if (!allowed.ok()) return Refuse(allowed.error().code, "refused: " + allowed.error().message);
    if (jog_active_) return Refuse(ErrorCode::kFailedPrecondition, "refused: a continuous jog is running");
    if (feed <= 0.0 || feed > options_.jog.max_rate) feed = options_.jog.max_rate;
    const std::vector<double> from = CurrentPosition();
    bool any = false;
    for (const auto& [letter, d] : delta) {
      const AxisProfile* axis = nullptr;
      for (const auto& a : options_.axes) {
        if (a.letter == letter) axis = &a;
      }
      if (axis == nullptr) return Refuse(ErrorCode::kInvalidArgument, std::string("no axis ") + letter + " on this controller");
      if (!std::isfinite(d)) return Refuse(ErrorCode::kInvalidArgument, "jog distance is not a number");
      const int i = GrblAxisIndex(letter);
      double target = from[i] + d;
      if (options_.soft_limits) {
        target = ClampJogTarget(from[i], target, *axis, options_.jog_limit_margin);  // clamp, don't refuse
      }
      const double step = AsSent(target - from[i]);
      if (std::fabs(step) < 1e-4) continue;
      line += letter + grbl::FormatNumber(step, kJogDecimals);
      any = true;
    }
    if (!any) return Refuse(ErrorCode::kUnreachable, "jog refused: already at the soft limit in that direction");
  }
  line += "F" + grbl::FormatNumber(feed, 1);
  return Send(line);
}

Status GrblClient::JogStart(const std::map<char, double>& direction, double feed) {
  std::lock_guard lock(mutex_);
  ANTHESIS_RETURN_IF_ERROR(CheckMotionAllowed());
  if (jog_active_) return MakeError(ErrorCode::kFailedPrecondition, "a jog is already running");
  if (snapshot_.state != MachineState::kIdle || !stream_.idle()) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "jog needs an idle machine with nothing queued (state " + snapshot_.state_text + ")");
  }
  double norm = 0.0;
  std::map<char, double> unit;
  for (const auto& [letter, v] : direction) {
    bool declared = false;
    for (const auto& a : options_.axes) declared = declared || a.letter == letter;
    if (!declared) return MakeError(ErrorCode::kInvalidArgument, std::string("no axis ") + letter + " on this controller");
    if (!std::isfinite(v)) return MakeError(ErrorCode::kInvalidArgument, "jog direction is not a number");
    norm += v * v;
  }
  norm = std::sqrt(norm);
  if (norm < 1e-9) return MakeError(ErrorCode::kInvalidArgument, "jog direction is zero");
  for (const auto& [letter, v] : direction) unit[letter] = v / norm;
  jog_direction_ = unit;
  jog_feed_ = (feed <= 0.0 || feed > options_.jog.max_rate) ? options_.jog.max_rate : feed;
  jog_active_ = true;
  jog_cancelling_ = false;
  jog_in_flight_ = 0;  // the stream is idle: nothing of an earlier jog is left
  jog_heartbeat_us_ = NowUs();
  jog_planned_ = CurrentPosition();
  resync_pending_ = true;  // where the jog stops is only known from the machine afterwards
  jog_watch_.notify_all();
  return Status::Ok();
}

void GrblClient::JogHeartbeat() {
  std::lock_guard lock(mutex_);
  jog_heartbeat_us_ = NowUs();
}

void GrblClient::JogStop() {
  // The byte first, without waiting for the client's lock (the I/O thread may hold it, or be
  // descheduled holding it); GRBL ignores 0x85 when it is not jogging.
  const bool written = WriteUrgent(grbl::realtime::kJogCancel);
  std::lock_guard lock(mutex_);
  if (!written) realtime_.push_front(grbl::realtime::kJogCancel);
  EndJog();
}

void GrblClient::EndJog() {
  if (!jog_active_) return;
  jog_active_ = false;
  jog_cancelling_ = true;
  for (const auto& done : stream_.DropQueued(kJogOwner)) FinishLine(done);  // never send them now
  if (jog_in_flight_ == 0) jog_cancelling_ = false;  // none was sent: no late line to cancel
}

bool GrblClient::WriteUrgent(uint8_t byte) {
  // One non-blocking byte from the calling thread; GRBL picks real-time bytes out of the stream
  // wherever they land, even between the bytes of a line.
  std::lock_guard lock(transport_mutex_);
  if (!transport_) return false;
  const char c = static_cast<char>(byte);
  if (!transport_->Write(std::string_view(&c, 1), 0).ok()) return false;
  if (byte == grbl::realtime::kJogCancel) {
    last_jog_cancel_sent_us_ = NowUs();
    ++jog_cancels_sent_;
  }
  return true;
}

void GrblClient::UrgentRealtime(uint8_t byte) {
  // Stops must not wait for the I/O thread to be scheduled; fall back to its queue if the port
  // cannot take the byte at once.
  if (!WriteUrgent(byte)) realtime_.push_front(byte);
}

void GrblClient::FeedHold() {
  const bool written = WriteUrgent(grbl::realtime::kFeedHold);
  std::lock_guard lock(mutex_);
  if (!written) realtime_.push_front(grbl::realtime::kFeedHold);
  // GRBL cancels a jog on a feed hold (it flushes the jog motion; there is nothing to resume).
  // The continuous jog ends here too, or its next increments, sent while the heartbeats go on,
  // would start the machine again right after the hold.
  if (jog_active_) {
    EndJog();
    AddMessage("jog stopped: feed hold");
  }
}

void GrblClient::CycleStart() {
  std::lock_guard lock(mutex_);
  realtime_.push_back(grbl::realtime::kCycleStart);
}

void GrblClient::JogCancel() {
  const bool written = WriteUrgent(grbl::realtime::kJogCancel);
  std::lock_guard lock(mutex_);
  if (!written) realtime_.push_front(grbl::realtime::kJogCancel);
  jog_active_ = false;
  for (const auto& done : stream_.DropQueued(kJogOwner)) FinishLine(done);
}

void GrblClient::SoftReset() {
  std::lock_guard lock(mutex_);
  jog_active_ = false;
  reset_expected_ = true;  // stop sending lines: the controller flushes its buffer
  reset_sent_us_ = NowUs();
  UrgentRealtime(grbl::realtime::kSoftReset);
}

void GrblClient::SendRealtime(uint8_t byte) {
  const bool override_byte = (byte >= 0x90 && byte <= 0x9E) || byte == 0xA0 || byte == 0xA1 ||
                             byte == grbl::realtime::kSafetyDoor;
  if (!override_byte) return;
  std::lock_guard lock(mutex_);
  realtime_.push_back(byte);
  if (byte == grbl::realtime::kSafetyDoor && jog_active_) {
    // A door opened during a jog cancels it in GRBL, as a feed hold does: no new increments.
    EndJog();
    AddMessage("jog stopped: safety door");
  }
}

void GrblClient::TrustPosition() {
  std::lock_guard lock(mutex_);
  if (snapshot_.link == LinkState::kReady && snapshot_.state != MachineState::kAlarm) {
    snapshot_.position_trusted = true;
    AddMessage("operator vouched for the machine position (not homed)");
  }
}

GrblClientOptions GrblClient::options() const {
  std::lock_guard lock(mutex_);
  return options_;
}

void GrblClient::SetAxes(const std::vector<AxisProfile>& axes, bool soft_limits) {
  std::lock_guard lock(mutex_);
  options_.axes = axes;
  options_.soft_limits = soft_limits;
  planned_.set_setup(InterpreterSetup());
}

Status GrblClient::Reconnect() {
  std::lock_guard lock(mutex_);
  if (snapshot_.link == LinkState::kReady || snapshot_.link == LinkState::kConnecting) {
    return MakeError(ErrorCode::kFailedPrecondition, "already connected");
  }
  if (snapshot_.link == LinkState::kClosed) return MakeError(ErrorCode::kFailedPrecondition, "client closed");
  reconnect_requested_ = true;
  return Status::Ok();
}

// ---- programs -------------------------------------------------------------------------------

Expected<uint64_t> GrblClient::StreamProgram(const std::vector<std::string>& lines, StreamOptions stream_options) {
  std::lock_guard lock(mutex_);
  if (snapshot_.link != LinkState::kReady) {
    return MakeError(ErrorCode::kFailedPrecondition, "not connected (" + snapshot_.link_message + ")");
  }
  auto program = std::make_shared<Program>();
  program->options = stream_options;
  gcode::Interpreter trial = planned_;
  bool moves = false;
  for (size_t k = 0; k < lines.size(); ++k) {
    auto prepared = grbl::PrepareLine(lines[k], options_.max_line_length);
    if (!prepared.ok()) {
      return MakeError(ErrorCode::kInvalidArgument, "line " + std::to_string(k + 1) + ": " + prepared.error().message);
    }
    const std::string& text = prepared->text;
    if (text.empty()) continue;  // comments and blank lines are not sent
    if (text[0] == '$') {
      return MakeError(ErrorCode::kInvalidArgument, "line " + std::to_string(k + 1) +
                                                        ": '$' commands are not allowed in a program");
    }
    auto parsed = gcode::ParseBlock(text, trial.setup().parse);
    if (std::holds_alternative<gcode::GcodeError>(parsed)) {
      return MakeError(ErrorCode::kInvalidArgument, "line " + std::to_string(k + 1) + " '" + Trim(text) +
                                                        "': " + std::get<gcode::GcodeError>(parsed).message);
    }
    auto result = trial.Execute(std::get<gcode::Block>(parsed));
    if (std::holds_alternative<gcode::GcodeError>(result)) {
      const auto& e = std::get<gcode::GcodeError>(result);
      return MakeError(e.grbl_code == -2 ? ErrorCode::kUnreachable : ErrorCode::kInvalidArgument,
                       "line " + std::to_string(k + 1) + " '" + Trim(text) + "': " +
                           (e.grbl_code == -2 ? "soft limit: " : "") + e.message);
    }
    moves = moves || !std::get<gcode::Execution>(result).segments.empty();
    program->lines.push_back(text);
    program->synchronising.push_back(grbl::IsSynchronising(text));
  }
  if (moves) ANTHESIS_RETURN_IF_ERROR(CheckMotionAllowed());
  const uint64_t id = next_program_++;
  program->status.id = id;
  program->status.total = program->lines.size();
  program->status.outcomes.assign(program->lines.size(), LineOutcome::kNotSent);
  program->status.state = ProgramState::kRunning;
  for (size_t k = 0; k < program->lines.size(); ++k) {
    grbl::StreamLine line;
    line.text = program->lines[k];
    line.exclusive = grbl::NeedsExclusiveSend(line.text);
    line.synchronising = program->synchronising[k];
    line.owner = id;
    line.index = static_cast<int64_t>(k);
    auto queued = stream_.Enqueue(line);
    if (!queued.ok()) {
      stream_.DropQueued(id);
      return MakeError(queued.error().code, "line " + std::to_string(k + 1) + ": " + queued.error().message);
    }
  }
  planned_ = trial;
  UpdateProgramSummary(*program);
  programs_[id] = program;
  return id;
}

std::optional<ProgramStatus> GrblClient::GetProgram(uint64_t id) const {
  std::lock_guard lock(mutex_);
  const auto it = programs_.find(id);
  if (it == programs_.end()) return std::nullopt;
  return it->second->status;
}

Status GrblClient::CancelProgram(uint64_t id) {
  std::lock_guard lock(mutex_);
  const auto it = programs_.find(id);
  if (it == programs_.end()) return MakeError(ErrorCode::kNotFound, "no program " + std::to_string(id));
  for (const auto& done : stream_.DropQueued(id)) FinishLine(done);
  Program& p = *it->second;
  if (p.status.state == ProgramState::kRunning || p.status.state == ProgramState::kQueued) {
    p.status.state = ProgramState::kCancelled;
    p.status.message = "cancelled by the operator; lines already sent still run";
  }
  resync_pending_ = true;
  return Status::Ok();
}

Status GrblClient::ResumeProgram(uint64_t id, const ResumeOptions& resume) {
  std::lock_guard lock(mutex_);
  const auto it = programs_.find(id);
  if (it == programs_.end()) return MakeError(ErrorCode::kNotFound, "no program " + std::to_string(id));
  Program& p = *it->second;
  if (p.status.state != ProgramState::kInterrupted) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     std::string("program is ") + ProgramStateName(p.status.state) + ", not interrupted");
  }
  if (!resume.operator_confirmed || resume.from_index < 0) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "refusing to resume blindly: lines " + std::to_string(p.status.first_unanswered + 1) +
                         ".. are unconfirmed; choose the line to restart from (suggested " +
                         std::to_string(p.status.suggested_resume + 1) + ") and confirm");
  }
  const int64_t limit = p.status.first_unanswered < 0 ? static_cast<int64_t>(p.lines.size())
                                                      : p.status.first_unanswered;
  if (resume.from_index > limit) {
    return MakeError(ErrorCode::kInvalidArgument, "cannot skip unanswered lines: resume at or before line " +
                                                      std::to_string(limit + 1));
  }
  ANTHESIS_RETURN_IF_ERROR(CheckMotionAllowed());
  // The modal state at the restart line, from a replay of everything before it.
  gcode::Interpreter replay(InterpreterSetup());
  replay.SetPosition(planned_.position());
  for (int64_t k = 0; k < resume.from_index; ++k) {
    auto parsed = gcode::ParseBlock(p.lines[k], replay.setup().parse);
    if (std::holds_alternative<gcode::Block>(parsed)) {
      gcode::Interpreter copy = replay;
      auto r = copy.Execute(std::get<gcode::Block>(parsed));
      if (std::holds_alternative<gcode::Execution>(r)) {
        replay = copy;
      } else {
        // Soft limits do not matter for the replay's modal state: replay without them.
        gcode::AxisSetup loose = replay.setup();
        loose.soft_limits = false;
        copy = replay;
        copy.set_setup(loose);
        if (std::holds_alternative<gcode::Execution>(copy.Execute(std::get<gcode::Block>(parsed)))) {
          copy.set_setup(replay.setup());
          replay = copy;
        }
      }
    }
  }
  if (!replay.absolute()) {
    return MakeError(ErrorCode::kFailedPrecondition, "line " + std::to_string(resume.from_index + 1) +
                                                         " is in incremental mode (G91): resuming there "
                                                         "would move by the wrong amounts");
  }
  // Validate the rest from where the machine is now.
  gcode::Interpreter trial = replay;
  trial.SetPosition(planned_.position());
  std::vector<std::string> preamble_and_rest = {replay.ModalPreamble()};
  for (size_t k = static_cast<size_t>(resume.from_index); k < p.lines.size(); ++k) {
    auto parsed = gcode::ParseBlock(p.lines[k], trial.setup().parse);
    if (std::holds_alternative<gcode::GcodeError>(parsed)) {
      return MakeError(ErrorCode::kInvalidArgument, "line " + std::to_string(k + 1) + ": " +
                                                        std::get<gcode::GcodeError>(parsed).message);
    }
    auto r = trial.Execute(std::get<gcode::Block>(parsed));
    if (std::holds_alternative<gcode::GcodeError>(r)) {
      return MakeError(ErrorCode::kUnreachable, "line " + std::to_string(k + 1) + ": " +
                                                    std::get<gcode::GcodeError>(r).message);
    }
  }
  grbl::StreamLine pre;
  pre.text = preamble_and_rest[0];
  pre.owner = kInternalOwner;
  auto queued = stream_.Enqueue(pre);
  if (!queued.ok()) return queued.error();
  for (size_t k = static_cast<size_t>(resume.from_index); k < p.lines.size(); ++k) {
    grbl::StreamLine line;
    line.text = p.lines[k];
    line.exclusive = grbl::NeedsExclusiveSend(line.text);
    line.synchronising = p.synchronising[k];
    line.owner = id;
    line.index = static_cast<int64_t>(k);
    auto q = stream_.Enqueue(line);
    if (!q.ok()) return q.error();
    p.status.outcomes[k] = LineOutcome::kNotSent;
  }
  planned_ = trial;
  p.status.state = ProgramState::kRunning;
  p.status.message = "resumed at line " + std::to_string(resume.from_index + 1);
  p.status.answered = 0;
  for (size_t k = 0; k < static_cast<size_t>(resume.from_index); ++k) {
    p.status.answered += p.status.outcomes[k] == LineOutcome::kOk || p.status.outcomes[k] == LineOutcome::kError;
  }
  UpdateProgramSummary(p);
  AddMessage("program " + std::to_string(id) + " " + p.status.message);
  return Status::Ok();
}

void GrblClient::UpdateProgramSummary(Program& p) {
  ProgramStatus& s = p.status;
  s.first_unanswered = -1;
  s.sent = 0;
  for (size_t k = 0; k < s.outcomes.size(); ++k) {
    const LineOutcome o = s.outcomes[k];
    const bool answered = o == LineOutcome::kOk || o == LineOutcome::kError || o == LineOutcome::kReplyLost;
    if (answered || o == LineOutcome::kUnconfirmed) ++s.sent;
    if (!answered && s.first_unanswered < 0) s.first_unanswered = static_cast<int64_t>(k);
  }
  const int64_t first = s.first_unanswered < 0 ? static_cast<int64_t>(s.outcomes.size()) : s.first_unanswered;
  s.suggested_resume = std::min<int64_t>(s.last_executed_sync + 1, first);
}

// ---- the I/O thread -------------------------------------------------------------------------

void GrblClient::Run() {
  while (!stop_) {
    std::string realtime;
    std::string lines;
    bool reopen = false;
    Transport* transport = nullptr;
    {
      std::lock_guard lock(mutex_);
      reopen = reconnect_requested_;
      reconnect_requested_ = false;
      transport = transport_.get();
      if (transport != nullptr) {
        const int64_t now = NowUs();
        PumpJog(now);
        CheckLiveness(now);
        while (!realtime_.empty()) {
          realtime.push_back(static_cast<char>(realtime_.front()));
          realtime_.pop_front();
        }
        if (realtime.find(static_cast<char>(grbl::realtime::kJogCancel)) != std::string::npos) jog_cancel_writing_ = true;
        PumpStream();
        lines.swap(outgoing_);
      }
    }
    if (reopen) {
      SerialOptions serial;
      serial.baud = options_.baud;
      auto opened = OpenSerialPort(options_.port, serial);
      std::lock_guard lock(mutex_);
      if (opened.ok()) {
        {
          std::lock_guard transport_lock(transport_mutex_);
          transport_ = std::move(opened).value();
        }
        StartConnecting();
        AddMessage("reconnected to " + options_.port);
      } else {
        snapshot_.link = LinkState::kLost;
        snapshot_.link_message = "reconnect failed: " + opened.error().message;
        changed_.notify_all();
      }
      continue;
    }
    if (transport == nullptr) {
      std::this_thread::sleep_for(std::chrono::milliseconds(options_.poll_interval_ms));
      continue;
    }
    // Real-time bytes first: they must never wait behind a line.
    Status written = Status::Ok();
    if (!realtime.empty()) {
      written = transport->Write(realtime, 200);
      if (written.ok() && realtime.find(static_cast<char>(grbl::realtime::kJogCancel)) != std::string::npos) {
        last_jog_cancel_sent_us_ = NowUs();
        jog_cancels_sent_ += static_cast<uint64_t>(std::count(realtime.begin(), realtime.end(),
                                                               static_cast<char>(grbl::realtime::kJogCancel)));
      }
      jog_cancel_writing_ = false;  // after the time above: a snapshot never sees neither
    }
    if (written.ok() && !lines.empty()) written = transport->Write(lines, 1000);
    if (!written.ok()) {
      std::lock_guard lock(mutex_);
      LinkLost(written.error().message);
      continue;
    }
    std::string bytes;
    auto n = transport->Read(bytes, options_.poll_interval_ms);
    std::lock_guard lock(mutex_);
    if (!n.ok()) {
      LinkLost(n.error().message);
      continue;
    }
    if (*n > 0) HandleBytes(bytes);
  }
}

void GrblClient::PumpStream() {
  if (snapshot_.reset_required || reset_expected_) return;
  const bool ready = snapshot_.link == LinkState::kReady || snapshot_.link == LinkState::kUnresponsive;
  while (true) {
    if (stream_.queued().empty()) return;
    // While connecting only the client's own version query may go.
    if (!ready && stream_.queued().front().owner != kInternalOwner) return;
    auto line = stream_.TakeSendable();
    if (!line) return;
    outgoing_ += line->text;
    outgoing_ += '\n';
    last_send_us_ = NowUs();
    idle_with_lines_since_us_ = -1;
    if (line->owner != 0 && line->owner != kJogOwner && line->owner != kInternalOwner) {
      auto it = programs_.find(line->owner);
      if (it != programs_.end()) {
        it->second->status.outcomes[line->index] = LineOutcome::kUnconfirmed;  // sent, no answer yet
        UpdateProgramSummary(*it->second);
      }
    }
  }
}

bool GrblClient::StopJogOnMissedHeartbeat(int64_t now) {
  if (!jog_active_ || now - jog_heartbeat_us_ <= static_cast<int64_t>(options_.jog.heartbeat_timeout_ms) * kUs) {
    return false;
  }
  // Dead-man: the GUI stopped confirming (key released unseen, window lost focus, UI hung).
  jog_active_ = false;
  jog_cancelling_ = true;
  for (const auto& done : stream_.DropQueued(kJogOwner)) FinishLine(done);
  if (jog_in_flight_ == 0) jog_cancelling_ = false;  // none was sent: no late line to cancel
  UrgentRealtime(grbl::realtime::kJogCancel);
  AddMessage("jog stopped: heartbeat missed");
  return true;
}

void GrblClient::WatchJog() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    if (!jog_active_) {
      jog_watch_.wait_for(lock, std::chrono::milliseconds(50));  // woken by JogStart and Close
      continue;
    }
    const int64_t now = NowUs();
    if (StopJogOnMissedHeartbeat(now)) continue;
    const int64_t deadline = jog_heartbeat_us_ + static_cast<int64_t>(options_.jog.heartbeat_timeout_ms) * kUs;
    jog_watch_.wait_for(lock, std::chrono::microseconds(std::max<int64_t>(deadline - now, 0) + 200));
  }
}

void GrblClient::PumpJog(int64_t now) {
  if (!jog_active_) return;
  if (snapshot_.link != LinkState::kReady || snapshot_.state == MachineState::kAlarm) {
    jog_active_ = false;
    realtime_.push_front(grbl::realtime::kJogCancel);
    AddMessage("jog stopped: controller not ready");
    return;
  }
  if (StopJogOnMissedHeartbeat(now)) return;  // the watchdog thread usually comes first
  while (jog_in_flight_ < options_.jog_queue_depth) {
    // Increment length so that the queued jog distance lets the planner reach the feed rate
    // (GRBL wiki, "Jogging": dt > v^2 / (2 a (N - 1))), but no longer, to keep latency low.
    const double v = jog_feed_ / 60.0;
    double accel = 1e300;
    for (const auto& [letter, u] : jog_direction_) {
      for (const auto& a : options_.axes) {
        if (a.letter == letter && std::fabs(u) > 1e-9) accel = std::min(accel, a.acceleration / std::fabs(u));
      }
    }
    if (!(accel < 1e299)) accel = 100.0;
    const int n = options_.jog_queue_depth;
    const double dt = std::max(0.025, 1.2 * v / (2.0 * accel * (n - 1)));
    const double s = v * dt;
    std::string line = "$J=G91G21";
    bool any = false;
    for (const auto& [letter, u] : jog_direction_) {
      const AxisProfile* axis = nullptr;
      for (const auto& a : options_.axes) {
        if (a.letter == letter) axis = &a;
      }
      const int i = GrblAxisIndex(letter);
      double target = jog_planned_[i] + u * s;
      if (options_.soft_limits) target = ClampJogTarget(jog_planned_[i], target, *axis, options_.jog_limit_margin);
      const double step = AsSent(target - jog_planned_[i]);
      if (std::fabs(step) < 1e-4) continue;
      line += letter + grbl::FormatNumber(step, kJogDecimals);
      jog_planned_[i] += step;
      any = true;
    }
    if (!any) return;  // at the soft limit: hold position until released
    line += "F" + grbl::FormatNumber(jog_feed_, 1);
    grbl::StreamLine jog;
    jog.text = line;
    jog.owner = kJogOwner;
    if (!stream_.Enqueue(jog).ok()) return;
    ++jog_in_flight_;
  }
}

void GrblClient::CheckLiveness(int64_t now) {
  // Status polling.
  const int64_t period = static_cast<int64_t>(1e6 / options_.status_poll_hz);
  if (snapshot_.link == LinkState::kConnecting) {
    if (now - last_query_us_ > 250 * kUs) {
      realtime_.push_back(grbl::realtime::kStatusQuery);  // a booting board drops early bytes
      last_query_us_ = now;
    }
    // Silent to `?`: GRBL ignores everything but a reset after a limit alarm. A soft reset
    // brings the banner (and leaves the machine locked in alarm, so nothing can move).
    if (!connect_reset_sent_ && last_rx_us_ == connect_started_us_ &&
        now - connect_started_us_ > static_cast<int64_t>(options_.connect_timeout_ms) * kUs / 3) {
      connect_reset_sent_ = true;
      reset_expected_ = true;
      reset_sent_us_ = now;
      realtime_.push_front(grbl::realtime::kSoftReset);
      AddMessage("no answer to status queries: sent a soft reset to get the banner");
    }
    if (now - connect_started_us_ > static_cast<int64_t>(options_.connect_timeout_ms) * kUs) {
      snapshot_.link = LinkState::kFailed;
      snapshot_.link_message = "no answer from a GRBL controller within " +
                               std::to_string(options_.connect_timeout_ms) +
                               " ms (wrong port or baud rate, or not GRBL)";
      for (const auto& done : stream_.DropAll()) FinishLine(done);
      changed_.notify_all();
    }
    return;
  }
  if (snapshot_.link != LinkState::kReady && snapshot_.link != LinkState::kUnresponsive) return;
  if (now - last_query_us_ >= period) {
    realtime_.push_back(grbl::realtime::kStatusQuery);
    last_query_us_ = now;
  }
  // Command deadlines ($ commands, homing). The line stays counted in the RX buffer.
  bool homing_in_flight = false;
  for (const auto& line : stream_.in_flight()) {
    const auto it = pending_.find(line.id);
    if (it == pending_.end()) continue;
    Pending& p = *it->second;
    homing_in_flight = homing_in_flight || p.homing;
    if (!p.resolved && p.deadline_us > 0 && now > p.deadline_us) {
      p.resolved = true;
      p.result.failure = MakeError(ErrorCode::kTimeout, "no answer to '" + Trim(p.result.sent) + "' within " +
                                                            std::to_string(p.timeout_ms) + " ms");
      p.result.outcome = LineOutcome::kUnconfirmed;
      p.promise.set_value(p.result);
      AddMessage(p.result.failure.message);
    }
  }
  // Liveness: GRBL answers `?` within milliseconds, except while homing (GRBL 1.1 is silent
  // then) and while it waits for a reset after a limit alarm.
  const bool silent_expected = homing_in_flight || snapshot_.reset_required || reset_expected_;
  const int64_t quiet = now - last_rx_us_;
  if (!silent_expected && quiet > static_cast<int64_t>(options_.response_timeout_ms) * kUs &&
      snapshot_.link == LinkState::kReady) {
    snapshot_.link = LinkState::kUnresponsive;
    snapshot_.link_message = "controller stopped answering (nothing for " + std::to_string(quiet / 1000) + " ms)";
    AddMessage(snapshot_.link_message);
    if (jog_active_) {
      jog_active_ = false;
      realtime_.push_front(grbl::realtime::kJogCancel);
    }
    changed_.notify_all();
  }
  if (reset_expected_ && now - reset_sent_us_ > 3000 * kUs && reset_sent_us_ > 0) {
    // The reset was sent but no banner came: the controller is not answering.
    reset_expected_ = false;
    snapshot_.link = LinkState::kUnresponsive;
    snapshot_.link_message = "no banner after a soft reset";
    changed_.notify_all();
  }
  // A lost `ok`: the controller is idle with an empty RX buffer (GRBL processes every received
  // line at once when idle) yet lines are still waiting for an answer.
  if (idle_with_lines_since_us_ > 0 && stream_.in_flight_count() > 0) {
    double dwell_s = 0.0;
    for (const auto& line : stream_.in_flight()) {
      const size_t g4 = line.text.find("G4P");
      if (g4 != std::string::npos) dwell_s += std::strtod(line.text.c_str() + g4 + 3, nullptr);
    }
    const int64_t wait = static_cast<int64_t>((1.0 + dwell_s) * 1e6);
    if (now - idle_with_lines_since_us_ > wait) {
      size_t presumed = 0;
      while (auto done = stream_.PresumeOldestDone()) {
        FinishLine(*done);
        ++presumed;
      }
      snapshot_.lost_replies += presumed;
      AddMessage("controller went idle without answering " + std::to_string(presumed) +
                 " line(s): presumed done, their replies were lost");
      idle_with_lines_since_us_ = -1;
    }
  }
}

void GrblClient::LinkLost(const std::string& why) {
  if (snapshot_.link == LinkState::kLost || snapshot_.link == LinkState::kClosed) return;
  snapshot_.link = LinkState::kLost;
  snapshot_.link_message = "link lost: " + why;
  AddMessage(snapshot_.link_message);
  snapshot_.homed = false;
  snapshot_.position_trusted = false;
  jog_active_ = jog_cancelling_ = false;
  jog_in_flight_ = 0;
  for (const auto& done : stream_.DropAll()) FinishLine(done);
  for (auto& [id, p] : programs_) {
    if (p->status.state == ProgramState::kRunning) {
      p->status.state = ProgramState::kInterrupted;
      p->status.message = "interrupted: link lost";
      UpdateProgramSummary(*p);
    }
  }
  {
    std::lock_guard transport_lock(transport_mutex_);
    transport_.reset();
  }
  realtime_.clear();
  outgoing_.clear();
  changed_.notify_all();
}

void GrblClient::HandleBytes(const std::string& bytes) {
  last_rx_us_ = NowUs();
  if (snapshot_.link == LinkState::kUnresponsive && !reset_expected_) {
    snapshot_.link = LinkState::kReady;
    snapshot_.link_message = "controller answering again";
    AddMessage(snapshot_.link_message);
  }
  std::vector<std::string> lines;
  assembler_.Feed(bytes, lines);
  for (const auto& line : lines) HandleLine(line);
  changed_.notify_all();
}

void GrblClient::HandleLine(const std::string& line) {
  const grbl::Message m = grbl::ParseLine(line);
  if (callback_) callback_(m);
  auto attach = [&] {
    // Response lines belong to the oldest line in flight (GRBL answers in order).
    if (stream_.in_flight().empty()) return;
    const auto it = pending_.find(stream_.in_flight().front().id);
    if (it != pending_.end()) it->second->result.lines.push_back(line);
  };
  switch (m.kind) {
    case MessageKind::kEmpty:
      return;
    case MessageKind::kOk:
      HandleAnswer(true, 0);
      return;
    case MessageKind::kError:
      HandleAnswer(false, m.code);
      return;
    case MessageKind::kAlarm:
      HandleAlarm(m.code);
      return;
    case MessageKind::kBanner: {
      if (!m.banner.IsAtLeast11()) {
        snapshot_.link = LinkState::kFailed;
        snapshot_.link_message = "unsupported firmware '" + Trim(m.banner.text) + "' (GRBL 1.1 or later needed)";
        for (const auto& done : stream_.DropAll()) FinishLine(done);
        return;
      }
      snapshot_.firmware = m.banner.firmware + " " + std::to_string(m.banner.major) + "." +
                           std::to_string(m.banner.minor) + (m.banner.revision ? std::string(1, m.banner.revision) : "");
      const bool connecting = snapshot_.link == LinkState::kConnecting;
      HandleReset(reset_expected_ ? "soft reset" : connecting ? "controller start-up" : "controller reset itself");
      if (connecting || snapshot_.link == LinkState::kUnresponsive) {
        snapshot_.link = LinkState::kReady;
        snapshot_.link_message = "connected to " + snapshot_.firmware + " on " + options_.port;
        // Ask for the build info: [OPT:] tells the real RX buffer size.
        grbl::StreamLine info;
        info.text = "$I";
        info.owner = kInternalOwner;
        info.exclusive = false;
        (void)stream_.Enqueue(info);  // a 3-byte line always fits
      }
      return;
    }
    case MessageKind::kStatus: {
      const grbl::StatusReport& r = m.status;
      snapshot_.state = r.state;
      snapshot_.substate = r.substate;
      snapshot_.state_text = r.state_text;
      if (!r.wco.empty()) snapshot_.wco = r.wco;
      if (!r.mpos.empty()) {
        snapshot_.mpos = r.mpos;
        snapshot_.wpos = r.mpos;
        for (size_t i = 0; i < snapshot_.wpos.size() && i < snapshot_.wco.size(); ++i) snapshot_.wpos[i] -= snapshot_.wco[i];
      } else if (!r.wpos.empty()) {
        snapshot_.wpos = r.wpos;
        snapshot_.mpos = r.wpos;
        for (size_t i = 0; i < snapshot_.mpos.size() && i < snapshot_.wco.size(); ++i) snapshot_.mpos[i] += snapshot_.wco[i];
      }
      snapshot_.feed = r.feed;
      snapshot_.spindle = r.spindle;
      snapshot_.pins = r.has_pins ? r.pins : std::string();
      if (r.overrides) {
        snapshot_.overrides = *r.overrides;
        snapshot_.accessories = r.accessories.value_or("");  // A: comes with Ov: only
      }
      snapshot_.line_number = r.line_number;
      snapshot_.planner_free = r.planner_free;
      snapshot_.rx_free = r.rx_free;
      snapshot_.status_reports++;
      snapshot_.last_status_us = NowUs();
      snapshot_.check_mode = r.state == MachineState::kCheck;
      if (snapshot_.link == LinkState::kConnecting && !version_asked_) {
        // The board did not reset when the port opened (no banner): ask for its version.
        version_asked_ = true;
        if (IsMotionState(r.state)) {
          AddMessage("controller was moving when we connected: stopping it with a reset");
          reset_expected_ = true;
          reset_sent_us_ = NowUs();
          realtime_.push_front(grbl::realtime::kSoftReset);
        } else {
          grbl::StreamLine info;
          info.text = "$I";
          info.owner = kInternalOwner;
          (void)stream_.Enqueue(info);  // a 3-byte line always fits
        }
      }
      if (r.state == MachineState::kAlarm && snapshot_.link == LinkState::kReady) {
        snapshot_.homed = false;
        snapshot_.position_trusted = false;
      }
      // Lost-`ok` watch: idle, RX empty (when reported), lines still unanswered.
      const bool rx_empty = !r.rx_free || *r.rx_free >= static_cast<int>(stream_.rx_buffer_bytes()) - 1;
      if ((r.state == MachineState::kIdle || r.state == MachineState::kAlarm) && stream_.in_flight_count() > 0 &&
          rx_empty && NowUs() - last_send_us_ > 100 * kUs) {
        if (idle_with_lines_since_us_ < 0) idle_with_lines_since_us_ = NowUs();
      } else {
        idle_with_lines_since_us_ = -1;
      }
      SyncPlanned();
      return;
    }
    case MessageKind::kFeedback: {
      attach();
      AddMessage("[MSG:" + m.text + "]");
      if (m.text == "Reset to continue") snapshot_.reset_required = true;
      if (m.text == "'$H'|'$X' to unlock") {
        snapshot_.state = MachineState::kAlarm;
        snapshot_.homed = false;
        snapshot_.position_trusted = false;
      }
      if (m.text == "Enabled") snapshot_.check_mode = true;
      if (m.text == "Disabled") {
        snapshot_.check_mode = false;
        reset_expected_ = true;  // GRBL resets itself after leaving check mode
        reset_sent_us_ = NowUs();
      }
      return;
    }
    case MessageKind::kOptions:
      attach();
      if (m.option_rx_bytes) stream_.set_rx_buffer_bytes(static_cast<size_t>(*m.option_rx_bytes));
      return;
    case MessageKind::kVersion: {
      attach();
      int major = 0, minor = 0;
      if (ParseVersion(m.text, &major, &minor)) {
        if (snapshot_.firmware.empty()) snapshot_.firmware = "Grbl " + m.text.substr(0, m.text.find('.', 2));
        if (snapshot_.link == LinkState::kConnecting) {
          if (major > 1 || (major == 1 && minor >= 1)) {
            snapshot_.link = LinkState::kReady;
            snapshot_.link_message = "connected to GRBL " + m.text + " on " + options_.port + " (no reset)";
            changed_.notify_all();
          } else {
            snapshot_.link = LinkState::kFailed;
            snapshot_.link_message = "unsupported firmware version " + m.text + " (GRBL 1.1 or later needed)";
          }
        }
      }
      return;
    }
    case MessageKind::kSetting:
    case MessageKind::kParameter:
    case MessageKind::kParserState:
    case MessageKind::kHelp:
    case MessageKind::kStartupLine:
    case MessageKind::kEcho:
    case MessageKind::kBracketOther:
    case MessageKind::kStartupRun:
      attach();
      return;
    case MessageKind::kUnknown:
      ++snapshot_.garbage_lines;
      if (snapshot_.garbage_lines <= 20 || snapshot_.garbage_lines % 100 == 0) {
        AddMessage("ignored unreadable line from the controller: '" + Trim(line) + "'");
      }
      return;
  }
}

void GrblClient::HandleAnswer(bool ok, int code) {
  auto done = stream_.OnAnswer(ok, code);
  idle_with_lines_since_us_ = -1;
  last_answer_us_ = NowUs();
  if (!done.ok()) {
    ++snapshot_.unexpected_answers;
    AddMessage(done.error().message);
    return;
  }
  FinishLine(*done);
}

void GrblClient::FinishLine(const CompletedLine& done) {
  const grbl::StreamLine& line = done.line;
  const bool ok = done.outcome == LineOutcome::kOk || done.outcome == LineOutcome::kReplyLost;
  if (done.outcome == LineOutcome::kError) {
    AddMessage("error:" + std::to_string(done.error_code) + " (" + grbl::ErrorText(done.error_code) + ") for '" +
               Trim(line.text) + "'");
  }
  if (line.owner == kJogOwner) {
    // Counted when queued, so a line dropped unsent counts down too (else the re-cancel below
    // never comes and the next jog has fewer slots).
    jog_in_flight_ = std::max(0, jog_in_flight_ - 1);
    if (jog_cancelling_ && !jog_active_ && jog_in_flight_ == 0) {
      // GRBL parses jog lines that were still in its RX buffer after the cancel completes, and
      // runs them: cancel again once the last one is answered (a refused last line ran nothing;
      // either way the stop is over).
      if (done.outcome == LineOutcome::kOk) realtime_.push_front(grbl::realtime::kJogCancel);
      jog_cancelling_ = false;
    }
    if (done.outcome == LineOutcome::kError && jog_active_) {
      jog_active_ = false;
      realtime_.push_front(grbl::realtime::kJogCancel);
      AddMessage("jog stopped: controller refused an increment");
    }
    resync_pending_ = true;
    return;
  }
  if (line.owner == kInternalOwner) return;
  if (line.owner != 0) {
    const auto it = programs_.find(line.owner);
    if (it == programs_.end()) return;
    Program& p = *it->second;
    p.status.outcomes[line.index] = done.outcome;
    if (done.outcome == LineOutcome::kOk || done.outcome == LineOutcome::kError ||
        done.outcome == LineOutcome::kReplyLost) {
      ++p.status.answered;
    }
    if (done.outcome == LineOutcome::kOk && line.synchronising) {
      p.status.last_executed_sync = std::max(p.status.last_executed_sync, line.index);
    }
    if (done.outcome == LineOutcome::kError) {
      p.any_error = true;
      if (p.options.stop_on_error && p.status.state == ProgramState::kRunning) {
        for (const auto& dropped : stream_.DropQueued(line.owner)) {
          p.status.outcomes[dropped.line.index] = LineOutcome::kNotSent;
        }
        p.status.state = ProgramState::kFailed;
        p.status.message = "error:" + std::to_string(done.error_code) + " (" + grbl::ErrorText(done.error_code) +
                           ") at line " + std::to_string(line.index + 1) + " '" + Trim(line.text) +
                           "'; stopped sending";
        resync_pending_ = true;
      }
    }
    UpdateProgramSummary(p);
    if (p.status.state == ProgramState::kRunning && p.status.answered == p.status.total) {
      p.status.state = p.any_error ? ProgramState::kFailed : ProgramState::kDone;
      if (p.any_error && p.status.message.empty()) p.status.message = "finished with errors";
    }
    return;
  }
  const auto it = pending_.find(line.id);
  if (it == pending_.end()) return;
  std::shared_ptr<Pending> pending = it->second;
  pending_.erase(it);
  if (ok && pending->homing) {
    snapshot_.homed = true;
    snapshot_.position_trusted = true;
    snapshot_.alarm = 0;
    snapshot_.alarm_text.clear();
    resync_pending_ = true;
  }
  if (ok && pending->unlock) {
    snapshot_.alarm = 0;
    snapshot_.alarm_text.clear();
    if (snapshot_.state == MachineState::kAlarm) snapshot_.state = MachineState::kIdle;
  }
  if (pending->resolved) return;  // it timed out earlier; the late answer only frees the buffer
  pending->resolved = true;
  CommandResult& r = pending->result;
  r.outcome = done.outcome;
  r.ok = ok;
  if (done.outcome == LineOutcome::kError) {
    r.error_code = done.error_code;
    r.error_text = grbl::ErrorText(done.error_code);
  } else if (done.outcome == LineOutcome::kNotSent) {
    r.failure = MakeError(ErrorCode::kCancelled, "not sent: " + dropped_reason_);
  } else if (done.outcome == LineOutcome::kUnconfirmed) {
    r.failure = MakeError(ErrorCode::kIoError, "sent, no answer (" + dropped_reason_ + "): may or may not have run");
  }
  pending->promise.set_value(r);
}

void GrblClient::HandleReset(const std::string& why) {
  dropped_reason_ = why;
  for (const auto& done : stream_.DropAll()) FinishLine(done);
  jog_active_ = jog_cancelling_ = false;
  jog_in_flight_ = 0;
  for (auto& [id, p] : programs_) {
    if (p->status.state == ProgramState::kRunning) {
      p->status.state = ProgramState::kInterrupted;
      p->status.message = "interrupted: " + why + " (the controller discarded its buffers)";
      UpdateProgramSummary(*p);
    }
  }
  const bool ours = reset_expected_;
  reset_expected_ = false;
  reset_sent_us_ = 0;
  snapshot_.reset_required = false;
  snapshot_.check_mode = false;
  if (!ours) {
    snapshot_.homed = false;
    snapshot_.position_trusted = false;
    if (snapshot_.link == LinkState::kReady) AddMessage(why + ": position may be lost, home again");
  }
  planned_.ResetModal();
  resync_pending_ = true;
  AddMessage(why);
}

void GrblClient::HandleAlarm(int code) {
  snapshot_.alarm = code;
  snapshot_.alarm_text = grbl::AlarmText(code);
  snapshot_.state = MachineState::kAlarm;
  snapshot_.homed = false;  // every alarm asks for a new homing cycle here
  snapshot_.position_trusted = false;
  if (code == 1 || code == 2) snapshot_.reset_required = true;
  AddMessage("ALARM:" + std::to_string(code) + ": " + snapshot_.alarm_text);
  if (jog_active_) jog_active_ = false;
  dropped_reason_ = "ALARM:" + std::to_string(code);
  // Nothing queued may run after an alarm; what is in flight is flushed by the reset.
  for (const auto& done : stream_.DropQueued(0)) FinishLine(done);
  for (auto& [id, p] : programs_) {
    if (p->status.state == ProgramState::kRunning) {
      p->status.state = ProgramState::kInterrupted;
      p->status.message = "interrupted: ALARM:" + std::to_string(code) + " (" + snapshot_.alarm_text + ")";
      UpdateProgramSummary(*p);
    }
  }
  changed_.notify_all();
}

void GrblClient::SyncPlanned() {
  // Follow GRBL: its parser position re-syncs with the machine after reset, homing, jogs and
  // cancels. Only when nothing is queued or in flight and the machine has settled.
  if (!resync_pending_ || !stream_.idle() || jog_active_) return;
  if (snapshot_.state != MachineState::kIdle && snapshot_.state != MachineState::kAlarm &&
      snapshot_.state != MachineState::kCheck) {
    return;
  }
  if (NowUs() - last_answer_us_ < 60 * kUs) return;
  // GRBL answers in order, so only a report read after the last answer and the last jog cancel
  // shows the machine after them: a jog line parsed after a cancel is then seen running, not the
  // idle gap before it.
  if (snapshot_.last_status_us <= std::max(last_answer_us_, last_jog_cancel_sent_us_.load())) return;
  gcode::AxisValues p = planned_.position();
  for (size_t i = 0; i < snapshot_.mpos.size() && i < static_cast<size_t>(gcode::kMaxAxes); ++i) p[i] = snapshot_.mpos[i];
  planned_.SetPosition(p);
  if (!snapshot_.wco.empty()) {
    gcode::AxisValues w{};
    for (size_t i = 0; i < snapshot_.wco.size() && i < static_cast<size_t>(gcode::kMaxAxes); ++i) w[i] = snapshot_.wco[i];
    planned_.SetWorkOffset(w);
  }
  resync_pending_ = false;
}

}  // namespace anthesis::robot
