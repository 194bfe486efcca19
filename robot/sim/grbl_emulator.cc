#include "robot/sim/grbl_emulator.h"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "robot/frame.h"
#include "robot/grbl_protocol.h"

namespace anthesis::robot::sim {

namespace {

constexpr int64_t kUnplugGraceUs = 20000;  // bytes already on the wire still arrive
constexpr size_t kMaxPendingOutput = 1 << 16;

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.4f", v);
  return buffer;
}

std::string OutputJson(const OutputEvent& e) {
  return "{\"type\":\"output\",\"time_s\":" + Num(e.time_s) + ",\"output\":\"" + JsonEscape(e.output) +
         "\",\"value\":\"" + JsonEscape(e.value) + "\",\"line_number\":" + std::to_string(e.line_number) +
         ",\"line\":\"" + JsonEscape(e.line) + "\",\"session\":" + std::to_string(e.session) + "}";
}

std::string ExecutedJson(const ExecutedLine& e) {
  return "{\"type\":\"executed\",\"time_s\":" + Num(e.time_s) + ",\"line_number\":" +
         std::to_string(e.line_number) + ",\"line\":\"" + JsonEscape(e.line) +
         "\",\"session\":" + std::to_string(e.session) + "}";
}

}  // namespace

Status EmulatorOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(machine.Validate());
  if (!(time_scale > 0.0 && time_scale <= 1000.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "time scale must be in (0, 1000]");
  }
  if (control_socket.size() >= sizeof(sockaddr_un::sun_path)) {
    return MakeError(ErrorCode::kInvalidArgument, "control socket path too long");
  }
  return Status::Ok();
}

GrblEmulator::GrblEmulator(EmulatorOptions options) : options_(std::move(options)) {}

GrblEmulator::~GrblEmulator() { Stop(); }

Status GrblEmulator::Start() {
  if (running_) return MakeError(ErrorCode::kFailedPrecondition, "emulator already running");
  ANTHESIS_RETURN_IF_ERROR(options_.Validate());
  auto pty = PseudoTerminal::Open(options_.pty_link);
  if (!pty.ok()) return pty.error();
  pty_ = std::move(pty).value();
  machine_ = std::make_unique<GrblMachine>(options_.machine);
  machine_->PowerUp(session_);
  machine_->TakeOutput();  // the boot banner goes nowhere: no one is listening yet
  if (!options_.control_socket.empty()) {
    control_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, options_.control_socket.c_str(), sizeof(addr.sun_path) - 1);
    ::unlink(options_.control_socket.c_str());
    if (control_fd_ < 0 || ::bind(control_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
        ::listen(control_fd_, 4) != 0) {
      const std::string why = std::strerror(errno);
      if (control_fd_ >= 0) ::close(control_fd_);
      control_fd_ = -1;
      pty_.reset();
      return MakeError(ErrorCode::kIoError, options_.control_socket + ": cannot listen: " + why);
    }
  }
  if (!options_.events_log.empty()) {
    std::ofstream log(options_.events_log, std::ios::trunc);
    if (!log) {
      pty_.reset();
      return MakeError(ErrorCode::kIoError, options_.events_log + ": cannot write");
    }
  }
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
  if (control_fd_ >= 0) control_thread_ = std::thread([this] { ServeControl(); });
  return Status::Ok();
}

void GrblEmulator::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (control_thread_.joinable()) control_thread_.join();
  if (control_fd_ >= 0) {
    ::close(control_fd_);
    control_fd_ = -1;
    ::unlink(options_.control_socket.c_str());
  }
  std::lock_guard lock(mutex_);
  pty_.reset();
  running_ = false;
}

std::string GrblEmulator::port() const {
  std::lock_guard lock(mutex_);
  if (!options_.pty_link.empty()) return options_.pty_link;
  return pty_ ? pty_->slave_path() : std::string();
}

void GrblEmulator::Run() {
  using Clock = std::chrono::steady_clock;
  auto last = Clock::now();
  while (!stop_) {
    int fd = -1;
    bool stalled = false;
    {
      std::lock_guard lock(mutex_);
      const int64_t now_us = NowUs();
      if (close_pty_at_us_ >= 0 && now_us >= close_pty_at_us_) {
        pty_.reset();  // the cable is out: the client's reads end
        close_pty_at_us_ = -1;
        attached_ = false;
      }
      if (replug_at_us_ >= 0 && now_us >= replug_at_us_) {
        replug_at_us_ = -1;
        auto pty = PseudoTerminal::Open(options_.pty_link);
        if (pty.ok()) {
          pty_ = std::move(pty).value();
          powered_ = true;
          ++session_;
          machine_->PowerUp(session_);
          machine_->TakeOutput();
          pending_output_.clear();
        } else {
          replug_at_us_ = now_us + 100000;  // try again shortly
        }
      }
      stalled = stall_until_us_ >= 0 && now_us < stall_until_us_;
      if (!stalled) stall_until_us_ = -1;
      if (pty_) fd = pty_->master_fd();
    }
    if (fd < 0 || stalled) {
      // Unplugged or hung: no reading, no answers, no motion.
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      last = Clock::now();
      continue;
    }
    pollfd p{fd, POLLIN, 0};
    ::poll(&p, 1, 1);
    std::string incoming;
    const bool attached = (p.revents & POLLHUP) == 0;
    if (!attached) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // poll returns at once
    if ((p.revents & POLLIN) != 0) {
      char buffer[1024];
      while (true) {
        const ssize_t n = ::read(fd, buffer, sizeof(buffer));
        if (n <= 0) break;
        incoming.append(buffer, static_cast<size_t>(n));
      }
    }
    const auto now = Clock::now();
    double dt = std::chrono::duration<double>(now - last).count();
    last = now;
    dt = std::min(dt, 0.05);  // a descheduled thread must not teleport the machine
    std::lock_guard lock(mutex_);
    if (!powered_) continue;
    if (attached && !attached_ && options_.reset_on_open) {
      machine_->PowerUp(session_);  // DTR reset: the board reboots when the port opens
      pending_output_.clear();
    }
    attached_ = attached;
    if (!incoming.empty()) machine_->Receive(incoming, static_cast<double>(NowUs()) * 1e-6);
    machine_->Advance(dt * options_.time_scale);
    pending_output_ += machine_->TakeOutput();
    if (pending_output_.size() > kMaxPendingOutput) pending_output_.erase(0, pending_output_.size() - kMaxPendingOutput);
    if (attached_ && !pending_output_.empty()) {
      const ssize_t n = ::write(fd, pending_output_.data(), pending_output_.size());
      if (n > 0) pending_output_.erase(0, static_cast<size_t>(n));
    } else if (!attached_) {
      pending_output_.clear();  // nobody listening: the bytes are lost, as on a real line
    }
    LogNewEvents();
  }
}

void GrblEmulator::LogNewEvents() {
  if (options_.events_log.empty()) return;
  const auto& outputs = machine_->outputs();
  const auto& executed = machine_->executed();
  if (logged_outputs_ == outputs.size() && logged_executed_ == executed.size()) return;
  std::ofstream log(options_.events_log, std::ios::app);
  for (; logged_outputs_ < outputs.size(); ++logged_outputs_) log << OutputJson(outputs[logged_outputs_]) << '\n';
  for (; logged_executed_ < executed.size(); ++logged_executed_) log << ExecutedJson(executed[logged_executed_]) << '\n';
}

void GrblEmulator::Unplug(int replug_after_ms) {
  std::lock_guard lock(mutex_);
  if (!powered_) return;
  machine_->PowerLoss();
  powered_ = false;
  const int64_t now = NowUs();
  close_pty_at_us_ = now + kUnplugGraceUs;
  replug_at_us_ = now + kUnplugGraceUs + std::max(0, replug_after_ms) * 1000LL;
}

void GrblEmulator::SendGarbage(const std::string& bytes) {
  std::lock_guard lock(mutex_);
  if (!bytes.empty()) {
    pending_output_ += bytes;
    return;
  }
  std::string noise;
  for (int i = 0; i < 48; ++i) {
    garbage_seed_ = garbage_seed_ * 1103515245u + 12345u;
    noise.push_back(static_cast<char>((garbage_seed_ >> 16) & 0xFF));
  }
  noise += "\r\n<Idle|MPos:1.0,2\r\nok\x7f\xff]]\r\n";  // broken reports and a stray `ok`-like line
  pending_output_ += noise;
}

void GrblEmulator::DropOks(int count) {
  std::lock_guard lock(mutex_);
  machine_->DropNextOks(count);
}

void GrblEmulator::Stall(int duration_ms) {
  std::lock_guard lock(mutex_);
  stall_until_us_ = NowUs() + std::max(0, duration_ms) * 1000LL;
}

void GrblEmulator::TripLimit(char axis, bool positive_end) {
  std::lock_guard lock(mutex_);
  machine_->TripLimitSwitch(axis, positive_end);
}

void GrblEmulator::ReleaseLimits() {
  std::lock_guard lock(mutex_);
  machine_->ReleaseLimitSwitches();
}

void GrblEmulator::RaiseAlarm(int code) {
  std::lock_guard lock(mutex_);
  machine_->RaiseAlarm(code);
}

EmulatorSnapshot GrblEmulator::Snapshot() const {
  std::lock_guard lock(mutex_);
  EmulatorSnapshot s;
  if (!machine_) return s;
  s.state = machine_->state();
  s.state_text = machine_->StateText();
  s.machine_position = machine_->machine_position();
  s.physical_position = machine_->physical_position();
  s.axis_count = machine_->axis_count();
  s.homed = machine_->homed();
  s.client_attached = attached_;
  s.powered = powered_;
  s.session = session_;
  s.sim_time_s = machine_->time_s();
  s.planner_blocks = machine_->planner_size();
  s.rx_used = machine_->rx_used();
  s.counters = machine_->counters();
  s.last_jog_cancel_s = machine_->last_jog_cancel_s();
  return s;
}

std::vector<OutputEvent> GrblEmulator::Outputs() const {
  std::lock_guard lock(mutex_);
  return machine_ ? machine_->outputs() : std::vector<OutputEvent>{};
}

std::vector<ExecutedLine> GrblEmulator::Executed() const {
  std::lock_guard lock(mutex_);
  return machine_ ? machine_->executed() : std::vector<ExecutedLine>{};
}

std::string GrblEmulator::HandleCommand(const std::string& command) {
  std::istringstream in(command);
  std::string verb;
  in >> verb;
  auto number = [&](double fallback) {
    double v = fallback;
    if (!(in >> v)) v = fallback;
    return v;
  };
  if (verb == "ping") return "ok";
  if (verb == "unplug") {
    Unplug(static_cast<int>(number(500)));
    return "ok";
  }
  if (verb == "garbage") {
    std::string rest;
    std::getline(in, rest);
    if (!rest.empty() && rest[0] == ' ') rest.erase(0, 1);
    SendGarbage(rest.empty() ? "" : rest + "\r\n");
    return "ok";
  }
  if (verb == "drop-ok") {
    DropOks(static_cast<int>(number(1)));
    return "ok";
  }
  if (verb == "stall") {
    Stall(static_cast<int>(number(2000)));
    return "ok";
  }
  if (verb == "limit") {
    std::string which;
    in >> which;
    if (which.size() != 2 || (which[1] != '+' && which[1] != '-')) return "error: limit needs an axis and a side, e.g. X+";
    TripLimit(which[0], which[1] == '+');
    return "ok";
  }
  if (verb == "release") {
    ReleaseLimits();
    return "ok";
  }
  if (verb == "alarm") {
    RaiseAlarm(static_cast<int>(number(1)));
    return "ok";
  }
  if (verb == "state") {
    const EmulatorSnapshot s = Snapshot();
    std::string pos;
    for (int a = 0; a < s.axis_count; ++a) pos += (a ? "," : "") + Num(s.machine_position[a]);
    return "{\"state\":\"" + JsonEscape(s.state_text) + "\",\"mpos\":[" + pos + "],\"homed\":" +
           (s.homed ? "true" : "false") + ",\"attached\":" + (s.client_attached ? "true" : "false") +
           ",\"powered\":" + (s.powered ? "true" : "false") + ",\"session\":" + std::to_string(s.session) +
           ",\"sim_time_s\":" + Num(s.sim_time_s) + ",\"lines_received\":" +
           std::to_string(s.counters.lines_received) + ",\"rx_overflow_bytes\":" +
           std::to_string(s.counters.rx_overflow_bytes) + ",\"max_rx_used\":" +
           std::to_string(s.counters.max_rx_used) + "}";
  }
  if (verb == "outputs") {
    std::string out = "[";
    for (const auto& e : Outputs()) out += (out.size() > 1 ? "," : "") + OutputJson(e);
    return out + "]";
  }
  if (verb == "executed") {
    std::string out = "[";
    for (const auto& e : Executed()) out += (out.size() > 1 ? "," : "") + ExecutedJson(e);
    return out + "]";
  }
  return "error: unknown command '" + verb +
         "' (ping, unplug [ms], garbage [text], drop-ok [n], stall [ms], limit X+|X-, release, alarm N, "
         "state, outputs, executed)";
}

void GrblEmulator::ServeControl() {
  while (!stop_) {
    pollfd p{control_fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    const int client = ::accept4(control_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (client < 0) continue;
    std::string buffer;
    char chunk[512];
    // One connection may send several commands; each gets one reply line.
    while (!stop_) {
      pollfd c{client, POLLIN, 0};
      if (::poll(&c, 1, 50) == 0) continue;
      const ssize_t n = ::read(client, chunk, sizeof(chunk));
      if (n <= 0) break;
      buffer.append(chunk, static_cast<size_t>(n));
      size_t eol = 0;
      while ((eol = buffer.find('\n')) != std::string::npos) {
        const std::string line = buffer.substr(0, eol);
        buffer.erase(0, eol + 1);
        const std::string reply = HandleCommand(line) + "\n";
        if (::write(client, reply.data(), reply.size()) < 0) break;
      }
    }
    ::close(client);
  }
}

}  // namespace anthesis::robot::sim
