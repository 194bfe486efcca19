// The GRBL 1.1 serial protocol, as text: what the controller sends (responses `ok`/`error:N`,
// push messages `ALARM:N`, `[MSG:...]`, `[GC:...]`, `$N=value`, the welcome banner, and the
// `<...>` real-time status report) parsed into values, the real-time command bytes, GRBL's
// error and alarm texts, and the cleaning a line needs before it may be sent.
// Pure functions, no I/O: the client, the emulator and the fuzz target share them.
// Reference: GRBL 1.1 "Interface" and "Commands" documents (gnea/grbl wiki); grblHAL and
// FluidNC speak the same grammar with more axes, states and fields, which are kept, not dropped.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "calibration/base/expected.h"

namespace anthesis::robot::grbl {

// Real-time commands: single bytes, picked off the serial stream by the controller at once,
// never queued behind lines and never answered with `ok`.
namespace realtime {
inline constexpr uint8_t kStatusQuery = '?';
inline constexpr uint8_t kCycleStart = '~';
inline constexpr uint8_t kFeedHold = '!';
inline constexpr uint8_t kSoftReset = 0x18;
inline constexpr uint8_t kSafetyDoor = 0x84;
inline constexpr uint8_t kJogCancel = 0x85;
inline constexpr uint8_t kFeedOverrideReset = 0x90;
inline constexpr uint8_t kFeedOverridePlus10 = 0x91;
inline constexpr uint8_t kFeedOverrideMinus10 = 0x92;
inline constexpr uint8_t kFeedOverridePlus1 = 0x93;
inline constexpr uint8_t kFeedOverrideMinus1 = 0x94;
inline constexpr uint8_t kRapidOverride100 = 0x95;
inline constexpr uint8_t kRapidOverride50 = 0x96;
inline constexpr uint8_t kRapidOverride25 = 0x97;
inline constexpr uint8_t kSpindleOverrideReset = 0x99;
inline constexpr uint8_t kSpindleOverridePlus10 = 0x9A;
inline constexpr uint8_t kSpindleOverrideMinus10 = 0x9B;
inline constexpr uint8_t kSpindleOverridePlus1 = 0x9C;
inline constexpr uint8_t kSpindleOverrideMinus1 = 0x9D;
inline constexpr uint8_t kSpindleStopToggle = 0x9E;
inline constexpr uint8_t kFloodToggle = 0xA0;
inline constexpr uint8_t kMistToggle = 0xA1;
}  // namespace realtime

// True for a byte GRBL treats as a real-time command (it must never appear inside a line).
bool IsRealtimeByte(uint8_t byte);

// GRBL 1.1's description of `error:N` and `ALARM:N` ("unknown error 99" beyond the table;
// grblHAL's extra alarms 10-17 are included).
std::string ErrorText(int code);
std::string AlarmText(int code);
// Alarms after which the machine position can no longer be trusted (re-home before moving).
bool AlarmLosesPosition(int code);

enum class MachineState { kUnknown, kIdle, kRun, kHold, kJog, kAlarm, kDoor, kCheck, kHome, kSleep, kTool };
const char* MachineStateName(MachineState state);
MachineState ParseMachineState(std::string_view name);

// One `<...>` report. Fields the report did not carry stay empty; a client keeps the last WCO,
// Ov and A it saw (GRBL sends them only now and then).
struct StatusReport {
  MachineState state = MachineState::kUnknown;
  int substate = -1;             // Hold:0/1, Door:0..3; -1 when absent
  std::string state_text;        // as sent, e.g. "Hold:1"
  std::vector<double> mpos;      // machine position (axis units), when the report has MPos
  std::vector<double> wpos;      // work position, when the report has WPos ($10 bit 0 clear)
  std::vector<double> wco;       // work coordinate offset, when present (WPos = MPos - WCO)
  std::optional<double> feed;        // current feed rate, units/min (FS: or F:)
  std::optional<double> spindle;     // spindle speed, rpm (FS: only)
  std::optional<int> planner_free;   // Bf: planner blocks available
  std::optional<int> rx_free;        // Bf: serial RX bytes available
  std::optional<long> line_number;   // Ln: the line executing
  std::string pins;                  // Pn: triggered inputs (X Y Z A B C limits, P D H R S ...)
  bool has_pins = false;
  std::optional<std::array<int, 3>> overrides;  // Ov: feed, rapid, spindle in percent
  std::optional<std::string> accessories;       // A: S/C spindle, F flood, M mist
  std::vector<std::pair<std::string, std::string>> other_fields;  // grblHAL/FluidNC extras

  bool PinTriggered(char pin) const { return pins.find(pin) != std::string::npos; }
};

// Parses "<Idle|MPos:0.000,0.000,0.000|FS:0,0>" (with or without the chevrons).
Expected<StatusReport> ParseStatusReport(std::string_view line);

struct Banner {
  std::string firmware;  // "Grbl", "GrblHAL"
  int major = 0;
  int minor = 0;
  char revision = '\0';  // the letter after the version ('h' in 1.1h), '\0' if none
  std::string text;      // the whole line
  bool IsAtLeast11() const { return major > 1 || (major == 1 && minor >= 1); }
};
// Recognises "Grbl 1.1h ['$' for help]", "GrblHAL 1.1f ['$' or '$HELP' for help]" and FluidNC's
// "Grbl 3.7 [FluidNC v3.7.8 ...]".
std::optional<Banner> ParseBanner(std::string_view line);

enum class MessageKind {
  kEmpty,        // a blank line (GRBL prints one before the banner)
  kOk,           // `ok`
  kError,        // `error:N` (code)
  kAlarm,        // `ALARM:N` (code)
  kStatus,       // `<...>` (status)
  kBanner,       // welcome message after power-up or reset (banner)
  kFeedback,     // `[MSG:text]` (text)
  kParserState,  // `[GC:...]` (text)
  kHelp,         // `[HLP:...]` (text)
  kParameter,    // `[G54:...]` ... `[TLO:...]`, `[PRB:...:1]` (name, values, probe_ok)
  kVersion,      // `[VER:...]` (text)
  kOptions,      // `[OPT:...]` (text; planner blocks / RX size when present)
  kEcho,         // `[echo:...]` (text)
  kBracketOther, // any other `[...]` push message (name, text)
  kSetting,      // `$N=value` from `$$` (setting_id, text = value)
  kStartupLine,  // `$Nn=line` from `$N` (setting_id = n, text = line)
  kStartupRun,   // `>line:ok` / `>line:error:N` (text, code = 0 or N)
  kUnknown,      // anything else (garbage, noise): text = the raw line
};
const char* MessageKindName(MessageKind kind);

struct Message {
  MessageKind kind = MessageKind::kUnknown;
  std::string raw;    // the line as received, without CR/LF
  int code = 0;       // error / alarm code
  std::string name;   // parameter or bracket message name ("G54", "PRB")
  std::string text;   // payload
  std::vector<double> values;  // parameter values
  bool probe_ok = false;
  int setting_id = -1;
  StatusReport status;
  Banner banner;
  // From `[OPT:...,blocks,rx]` (GRBL 1.1f+, grblHAL): planner blocks and RX buffer bytes.
  std::optional<int> option_planner_blocks;
  std::optional<int> option_rx_bytes;
};

// Classifies and parses one line from the controller. Never fails: malformed input is kUnknown.
Message ParseLine(std::string_view line);

// Splits the byte stream into lines. GRBL ends lines with CR LF; a lone LF or CR also ends one.
// Bytes that are not printable ASCII are dropped; an over-long run without an end of line is
// cut and reported as a line of its own, so garbage can never grow the buffer without bound.
class LineAssembler {
 public:
  explicit LineAssembler(size_t max_line_length = 512) : max_line_length_(max_line_length) {}
  // Appends the complete lines found in `bytes` to `lines`; keeps a partial line for later.
  void Feed(std::string_view bytes, std::vector<std::string>& lines);
  void Clear() { partial_.clear(); }
  const std::string& partial() const { return partial_; }
  size_t dropped_bytes() const { return dropped_; }

 private:
  size_t max_line_length_;
  std::string partial_;
  size_t dropped_ = 0;
  bool last_was_cr_ = false;
};

// A line made ready for sending: comments and white space removed (GRBL's own pre-parser does
// the same, so the meaning is unchanged and fewer bytes use the RX buffer), letters upper-cased.
// Rejected: real-time bytes (`?`, `!`, `~` and 0x80+) that GRBL would execute instead of queue,
// control characters, an unclosed comment, and a result longer than max_length characters.
struct PreparedLine {
  std::string text;  // without the final LF
  bool empty() const { return text.empty(); }
};
Expected<PreparedLine> PrepareLine(std::string_view line, size_t max_length = 79);

// Formats a number for a G-code word: fixed point, at most `decimals` places, no trailing zeros
// ("10", "-2.5", "0.001"); NaN and infinities are refused by the callers before this.
std::string FormatNumber(double value, int decimals = 3);

}  // namespace anthesis::robot::grbl
