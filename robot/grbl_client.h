// One client for every GRBL 1.1 controller (GRBL, grblHAL, FluidNC; a 3-axis gantry in mm or a
// 6-axis arm in degrees). A private thread owns the port: it streams lines with character
// counting, sends real-time bytes at once, polls status, parses every message, watches the
// controller's liveness and runs the jog dead-man. Every public method returns at once and is
// safe from any thread (a GUI's UI thread included): state comes back as snapshots, answers
// as futures (poll them with wait_for(0)) or as an optional callback on the client's thread.
//
// Stop bytes (jog cancel, feed hold, soft reset) are written at once from the calling thread
// (one non-blocking byte) as well as never waiting behind lines, so a stop does not depend on the
// I/O thread being scheduled.
//
// Safety, before anything is sent:
//   - every line is cleaned (comments, spaces) and refused if it holds a real-time character;
//   - every motion (lines, programs, jogs) is interpreted against the soft limits from the rig
//     profile and refused if any target leaves them; jogs are clamped to them instead;
//   - motion is refused until homed (after connecting, after any alarm, after a reconnect),
//     unless the operator vouches for the position (TrustPosition);
//   - after an alarm or reset, queued lines are dropped, never sent into the new state.
// After a disconnect the client knows, line by line, what was answered, what was sent without
// an answer, and what was never sent; it never resumes a program by itself.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "calibration/base/expected.h"
#include "robot/gcode.h"
#include "robot/grbl_protocol.h"
#include "robot/grbl_stream.h"
#include "robot/rig_profile.h"
#include "robot/transport.h"

namespace anthesis::robot {

struct GrblClientOptions {
  std::string port;                  // device path, or a pty (the emulator's port())
  int baud = 115200;
  std::vector<AxisProfile> axes;     // letters, units and soft limits (machine coordinates)
  bool soft_limits = true;           // check every target against the axes' min/max
  bool require_homing = true;        // refuse motion until homed in this connection
  int rx_buffer_bytes = 128;         // until the controller's [OPT:] says otherwise
  size_t max_line_length = 79;       // GRBL's line buffer holds 80 bytes with the terminator
  double status_poll_hz = 10.0;
  int connect_timeout_ms = 5000;     // banner or version answer after opening
  int response_timeout_ms = 5000;    // `$` commands that only print or set; and liveness
  int homing_timeout_ms = 120000;
  JogProfile jog;
  int jog_queue_depth = 3;           // continuous-jog increments kept in the planner
  // Jogs clamped to a soft limit stop this far inside it (axis units). The client knows where
  // a jog starts only from the last status report, rounded to 3 decimals (up to 0.0005 off),
  // and GRBL refuses a jog that passes a limit by any amount (error:15); a refused increment
  // stops the jog. 0.001 covers the rounding plus the increments' 4-decimal formatting.
  double jog_limit_margin = 0.001;
  int poll_interval_ms = 2;          // the I/O loop's longest sleep (real-time latency bound)

  // From a rig profile's controller; an empty port keeps the profile's.
  static GrblClientOptions FromProfile(const ControllerProfile& profile, const std::string& port = "",
                                       int baud = 0);
  Status Validate() const;
};

enum class LinkState {
  kConnecting,    // port open, waiting for the banner or the version answer
  kReady,         // talking to a GRBL 1.1 controller
  kUnresponsive,  // port open but the controller stopped answering (stalled)
  kLost,          // the port went away (unplugged, pty closed) — Reconnect() to try again
  kFailed,        // no banner in time, or not GRBL 1.1
  kClosed,        // Close() was called
};
const char* LinkStateName(LinkState state);

struct MachineSnapshot {
  LinkState link = LinkState::kConnecting;
  std::string link_message;        // why the link is in its state (one line)
  std::string firmware;            // "Grbl 1.1h" (banner or [VER:])
  grbl::MachineState state = grbl::MachineState::kUnknown;
  int substate = -1;
  std::string state_text;          // "Hold:1"
  std::vector<double> mpos;        // machine position (axis units), from the last report
  std::vector<double> wpos;        // work position (from MPos and the last WCO)
  std::vector<double> wco;
  std::optional<double> feed;
  std::optional<double> spindle;
  std::string pins;                // triggered inputs from Pn:
  std::array<int, 3> overrides{100, 100, 100};
  std::string accessories;         // from A:
  std::optional<long> line_number;
  std::optional<int> planner_free;
  std::optional<int> rx_free;
  int alarm = 0;                   // last alarm code while in alarm (0 = none)
  std::string alarm_text;
  bool reset_required = false;     // a hard/soft limit alarm waits for SoftReset()
  bool homed = false;
  bool position_trusted = false;   // homed, or vouched for by the operator
  bool position_settling = false;  // after a stop, reset or homing: motion waits for the next status report
  bool check_mode = false;
  bool jogging = false;            // a continuous jog is active
  bool jog_stopping = false;       // a jog's 0x85 waits to go out, or its re-cancel after late lines does
  int rx_buffer_bytes = 128;
  size_t lines_in_flight = 0;
  size_t bytes_in_flight = 0;
  size_t lines_queued = 0;
  size_t max_bytes_in_flight = 0;  // high-water mark
  uint64_t status_reports = 0;
  int64_t last_status_us = 0;      // robot::NowUs() of the last report
  uint64_t garbage_lines = 0;      // unparseable lines received
  uint64_t unexpected_answers = 0; // `ok`/`error` with nothing in flight
  uint64_t lost_replies = 0;       // lines presumed done because their `ok` never came
  int64_t last_jog_cancel_sent_us = 0;  // robot::NowUs() when the last 0x85 went out
  uint64_t jog_cancels_sent = 0;        // 0x85 bytes written since the client opened
  std::vector<std::string> messages;  // recent [MSG:], alarms, errors, warnings (newest last)
};

struct CommandResult {
  bool ok = false;               // `ok` received
  int error_code = 0;            // from `error:N`
  std::string error_text;        // GRBL's meaning of the error
  Error failure;                 // when !ok and error_code == 0: refused, timeout, reset, lost
  std::vector<std::string> lines;  // response lines before the `ok` ($$ settings, [GC:], ...)
  std::string sent;              // the line as sent
  grbl::LineOutcome outcome = grbl::LineOutcome::kNotSent;
  std::string Describe() const;  // one line
};
using CommandFuture = std::shared_future<CommandResult>;

// A settings dump (`$$`), id -> value text.
using GrblSettings = std::map<int, std::string>;
Expected<GrblSettings> ParseSettings(const CommandResult& result);

enum class ProgramState { kQueued, kRunning, kDone, kFailed, kInterrupted, kCancelled };
const char* ProgramStateName(ProgramState state);

struct ProgramStatus {
  uint64_t id = 0;
  ProgramState state = ProgramState::kQueued;
  size_t total = 0;
  size_t sent = 0;
  size_t answered = 0;             // ok or error
  std::vector<grbl::LineOutcome> outcomes;  // per line; kNotSent until it is answered
  int64_t first_unanswered = -1;   // index of the first line without an answer
  int64_t last_executed_sync = -1; // last synchronising line (G4, M-code) answered ok: it ran
  int64_t suggested_resume = 0;    // where a resume should start after an interruption
  std::string message;             // why it failed / was interrupted
  double Fraction() const { return total == 0 ? 1.0 : static_cast<double>(answered) / total; }
};

struct StreamOptions {
  bool stop_on_error = true;   // stop sending at the first error:N (lines in flight still run)
};

struct ResumeOptions {
  int64_t from_index = -1;     // the line to restart from (required; see ProgramStatus)
  bool operator_confirmed = false;  // the operator has seen what ran and chose the line
};

class GrblClient {
 public:
  using MessageCallback = std::function<void(const grbl::Message&)>;

  // Opens the port and starts connecting in the background; fails only if the port cannot be
  // opened or the options are bad.
  static Expected<std::unique_ptr<GrblClient>> Open(GrblClientOptions options);
  // The same over a given transport (the in-memory one in unit tests).
  static Expected<std::unique_ptr<GrblClient>> OpenWith(GrblClientOptions options,
                                                        std::unique_ptr<Transport> transport);
  ~GrblClient();
  GrblClient(const GrblClient&) = delete;
  GrblClient& operator=(const GrblClient&) = delete;

  MachineSnapshot Snapshot() const;
  GrblClientOptions options() const;
  // Blocks until the link is ready or failed (CLI and tests only, never a UI thread).
  Status WaitReady(int timeout_ms);
  // Blocks until the machine reports Idle with nothing queued or in flight (or the timeout).
  Status WaitIdle(int timeout_ms);
  // Called on the client's thread for every parsed message, with the client's lock held: keep
  // it short and do not call back into the client from it (queue the work instead).
  void SetMessageCallback(MessageCallback callback);

  // Any line: G-code or `$` command. Checked (cleaning, soft limits, homing) before queuing.
  CommandFuture Send(const std::string& line);
  CommandFuture Home();                       // `$H` (homing timeout applies)
  CommandFuture Unlock();                     // `$X`
  CommandFuture ReadSettings();               // `$$`
  CommandFuture WriteSetting(int id, double value);
  CommandFuture ReadParameters();             // `$#`
  CommandFuture ReadParserState();            // `$G`
  CommandFuture ReadBuildInfo();              // `$I`
  CommandFuture SetCheckMode(bool enabled);   // `$C`
  // A move in machine coordinates (G53); feed 0 = rapid (G0). Keys are axis letters.
  CommandFuture MoveTo(const std::map<char, double>& target, double feed = 0.0);
  // One step jog ($J=G91 G21 ...), clamped to the soft limits; feed 0 = the profile's jog rate.
  CommandFuture JogStep(const std::map<char, double>& delta, double feed = 0.0);

  // Continuous jog with a dead-man: starts moving along `direction` (per-axis signs or unit
  // vector components) at `feed` (0 = jog max rate) and keeps going while Heartbeat() is
  // called more often than the profile's heartbeat timeout; JogStop(), a missed heartbeat, an
  // alarm or a lost link cancel it with 0x85 within milliseconds.
  Status JogStart(const std::map<char, double>& direction, double feed = 0.0);
  void JogHeartbeat();
  void JogStop();

  // Real-time commands (sent ahead of every queued line).
  void FeedHold();  // `!`; also ends a continuous jog (GRBL cancels a jog on a hold)
  void CycleStart();
  void SoftReset();
  void JogCancel();
  void SendRealtime(uint8_t byte);  // overrides (0x90-0xA1), safety door (ends a jog); others ignored

  // Programs: every line is validated first (all targets inside the soft limits), then streamed.
  Expected<uint64_t> StreamProgram(const std::vector<std::string>& lines, StreamOptions options = {});
  std::optional<ProgramStatus> GetProgram(uint64_t id) const;
  Status CancelProgram(uint64_t id);  // drops what is not sent; what is in flight still runs
  // Restarts an interrupted program from an explicit line, after the operator chose it, with the
  // modal state (units, distance mode, feed) of that line restored first. Requires a homed
  // machine and an absolute (G90) distance mode at that line.
  Status ResumeProgram(uint64_t id, const ResumeOptions& options);

  // New axes and soft limits (e.g. learnt from the controller's $$ when there is no rig profile).
  void SetAxes(const std::vector<AxisProfile>& axes, bool soft_limits);

  // The operator confirms the machine position is valid without homing (e.g. homed by an
  // earlier session, power kept). Cleared by any alarm, reset or reconnect.
  void TrustPosition();
  // Reopens the port after a loss (same path: the emulator keeps its link across unplugs).
  Status Reconnect();
  void Close();

 private:
  struct Pending;  // a command waiting for its answer
  struct Program;

  explicit GrblClient(GrblClientOptions options);
  void Run();
  void StartConnecting();
  void HandleBytes(const std::string& bytes);
  void HandleLine(const std::string& line);
  void HandleAnswer(bool ok, int code);
  void HandleReset(const std::string& why);
  void HandleAlarm(int code);
  void FinishLine(const grbl::CompletedLine& done);
  void LinkLost(const std::string& why);
  void PumpStream();
  void PumpJog(int64_t now_us);
  void WatchJog();
  bool StopJogOnMissedHeartbeat(int64_t now_us);  // with mutex_ held; true when it stopped the jog
  // Ends a continuous jog (with mutex_ held; its stop byte is the caller's): no more increments,
  // queued ones dropped, and a re-cancel once the last one sent is answered.
  void EndJog();
  void CheckLiveness(int64_t now_us);
  void SyncPlanned();
  void AddMessage(const std::string& text);
  void UrgentRealtime(uint8_t byte);  // write a stop byte at once (caller holds the lock)
  bool WriteUrgent(uint8_t byte);     // the write itself (takes only transport_mutex_)
  CommandFuture Refuse(ErrorCode code, const std::string& message);
  CommandFuture Enqueue(const std::string& prepared, int timeout_ms, uint64_t program = 0, int64_t index = -1);
  Status CheckMotionAllowed() const;
  std::vector<double> CurrentPosition() const;
  gcode::AxisSetup InterpreterSetup() const;
  void UpdateProgramSummary(Program& p);

  GrblClientOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::unique_ptr<Transport> transport_;  // replaced only by the I/O thread, under both locks
  std::mutex transport_mutex_;            // for stop bytes written from other threads
  std::atomic<int64_t> last_jog_cancel_sent_us_{0};
  std::atomic<bool> jog_cancel_writing_{false};  // the I/O thread holds a 0x85 taken from realtime_
  std::atomic<uint64_t> jog_cancels_sent_{0};
  std::thread thread_;
  // The jog dead-man runs on its own thread: the I/O thread can sit in the kernel's tty read
  // path (poll waits for the tty buffer work) for hundreds of ms when the machine is overloaded.
  std::thread jog_watchdog_;
  std::condition_variable jog_watch_;  // a jog started, or the client closes
  std::atomic<bool> stop_{false};
  MachineSnapshot snapshot_;
  MessageCallback callback_;
  grbl::LineAssembler assembler_;
  grbl::StreamAccounting stream_;
  std::map<uint64_t, std::shared_ptr<Pending>> pending_;  // by stream line id
  std::map<uint64_t, std::shared_ptr<Program>> programs_;
  uint64_t next_program_ = 1;
  gcode::Interpreter planned_;     // predicted state at the end of everything queued
  std::deque<uint8_t> realtime_;   // bytes to send before anything else
  bool reconnect_requested_ = false;
  bool reset_expected_ = false;    // we sent 0x18 (or $C off): the banner is ours
  int64_t connect_started_us_ = 0;
  int64_t last_query_us_ = 0;
  int64_t last_rx_us_ = 0;
  int64_t idle_with_lines_since_us_ = -1;
  bool version_asked_ = false;
  bool connect_reset_sent_ = false;
  bool resync_pending_ = true;     // planned_ may differ from the machine until the next idle report
  std::string outgoing_;           // lines taken from the stream, to write this loop
  int64_t last_send_us_ = 0;
  int64_t last_answer_us_ = 0;
  int64_t reset_sent_us_ = 0;
  std::string dropped_reason_ = "cancelled";
  // Continuous jog.
  bool jog_active_ = false;
  bool jog_cancelling_ = false;
  std::map<char, double> jog_direction_;
  double jog_feed_ = 0.0;
  int64_t jog_heartbeat_us_ = 0;
  std::vector<double> jog_planned_;  // machine position at the end of the sent increments
  int jog_in_flight_ = 0;
};

}  // namespace anthesis::robot
