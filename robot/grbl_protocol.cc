#include "robot/grbl_protocol.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace anthesis::robot::grbl {

bool IsRealtimeByte(uint8_t byte) {
  return byte == realtime::kStatusQuery || byte == realtime::kCycleStart ||
         byte == realtime::kFeedHold || byte == realtime::kSoftReset || byte >= 0x80;
}

std::string ErrorText(int code) {
  switch (code) {
    case 1: return "G-code words consist of a letter and a value; the letter was not found";
    case 2: return "a numeric value is missing or malformed";
    case 3: return "'$' system command not recognised or not supported";
    case 4: return "negative value for a value that must be positive";
    case 5: return "homing is not enabled in the settings ($22)";
    case 6: return "step pulse time must be at least 3 us";
    case 7: return "EEPROM read failed; settings restored to defaults";
    case 8: return "'$' command only allowed when the machine is idle";
    case 9: return "G-code is locked out while in alarm or jog state";
    case 10: return "soft limits cannot be enabled without homing";
    case 11: return "line longer than the controller's line buffer; not executed";
    case 12: return "setting would make the step rate exceed the maximum supported";
    case 13: return "safety door opened; door state entered";
    case 14: return "build info or startup line too long for EEPROM; not stored";
    case 15: return "jog target exceeds the machine travel; jog ignored";
    case 16: return "jog command without '=' or with prohibited G-code";
    case 17: return "laser mode requires PWM output";
    case 20: return "unsupported or invalid G-code command";
    case 21: return "more than one G-code command of the same modal group in the block";
    case 22: return "feed rate not set";
    case 23: return "G-code command needs an integer value";
    case 24: return "more than one command in the block needs the axis words";
    case 25: return "a G-code word is repeated in the block";
    case 26: return "no axis words for a command (or modal state) that needs them";
    case 27: return "line number out of range (1..9999999)";
    case 28: return "a required P or L value word is missing";
    case 29: return "G59.x work coordinate systems are not supported";
    case 30: return "G53 is only allowed with G0 and G1";
    case 31: return "axis words in the block but no command or modal state uses them";
    case 32: return "G2/G3 arc without an axis word in the selected plane";
    case 33: return "motion command target is invalid";
    case 34: return "arc radius value is invalid";
    case 35: return "G2/G3 arc without an offset word in the selected plane";
    case 36: return "unused value words in the block";
    case 37: return "G43.1 tool length offset not on the configured tool length axis";
    case 38: return "tool number greater than the maximum supported";
    default: return "unknown error " + std::to_string(code);
  }
}

std::string AlarmText(int code) {
  switch (code) {
    case 1: return "hard limit triggered; position likely lost, re-home";
    case 2: return "soft limit: motion target exceeds the machine travel; position kept";
    case 3: return "reset while in motion; position likely lost, re-home";
    case 4: return "probe fail: probe not in the expected initial state";
    case 5: return "probe fail: probe did not contact within the programmed travel";
    case 6: return "homing fail: the homing cycle was reset";
    case 7: return "homing fail: safety door opened during homing";
    case 8: return "homing fail: pull-off did not clear the limit switch";
    case 9: return "homing fail: limit switch not found within the search distance";
    case 10: return "e-stop asserted; clear it and reset";
    case 11: return "homing required; run $H";
    case 12: return "limit switch engaged; clear it before continuing";
    case 13: return "probe protection triggered";
    case 14: return "spindle at-speed timeout";
    case 15: return "homing fail: second switch of an auto-squared axis not found";
    case 16: return "power-on self test failed";
    case 17: return "motor fault";
    default: return "unknown alarm " + std::to_string(code);
  }
}

bool AlarmLosesPosition(int code) {
  // Soft limit (2) and probe failures (4, 5) stop with the position kept; the rest may not.
  return !(code == 2 || code == 4 || code == 5 || code == 13 || code == 14);
}

const char* MachineStateName(MachineState state) {
  switch (state) {
    case MachineState::kUnknown: return "Unknown";
    case MachineState::kIdle: return "Idle";
    case MachineState::kRun: return "Run";
    case MachineState::kHold: return "Hold";
    case MachineState::kJog: return "Jog";
    case MachineState::kAlarm: return "Alarm";
    case MachineState::kDoor: return "Door";
    case MachineState::kCheck: return "Check";
    case MachineState::kHome: return "Home";
    case MachineState::kSleep: return "Sleep";
    case MachineState::kTool: return "Tool";
  }
  return "Unknown";
}

MachineState ParseMachineState(std::string_view name) {
  static constexpr MachineState kAll[] = {MachineState::kIdle,  MachineState::kRun,
                                          MachineState::kHold,  MachineState::kJog,
                                          MachineState::kAlarm, MachineState::kDoor,
                                          MachineState::kCheck, MachineState::kHome,
                                          MachineState::kSleep, MachineState::kTool};
  for (MachineState s : kAll) {
    if (name == MachineStateName(s)) return s;
  }
  return MachineState::kUnknown;
}

namespace {

std::vector<std::string_view> Split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  size_t start = 0;
  while (true) {
    const size_t at = text.find(separator, start);
    if (at == std::string_view::npos) {
      parts.push_back(text.substr(start));
      return parts;
    }
    parts.push_back(text.substr(start, at - start));
    start = at + 1;
  }
}

bool ParseDouble(std::string_view text, double* out) {
  if (text.empty() || text.size() > 40) return false;
  char buffer[48];
  text.copy(buffer, text.size());
  buffer[text.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(buffer, &end);
  if (end != buffer + text.size() || errno == ERANGE || !std::isfinite(value)) return false;
  *out = value;
  return true;
}

bool ParseInt(std::string_view text, long* out) {
  if (text.empty() || text.size() > 18) return false;
  long value = 0;
  size_t i = 0;
  bool negative = false;
  if (text[0] == '-' || text[0] == '+') {
    negative = text[0] == '-';
    i = 1;
    if (text.size() == 1) return false;
  }
  for (; i < text.size(); ++i) {
    if (text[i] < '0' || text[i] > '9') return false;
    value = value * 10 + (text[i] - '0');
  }
  *out = negative ? -value : value;
  return true;
}

bool ParseNumberList(std::string_view text, std::vector<double>* out) {
  out->clear();
  for (std::string_view part : Split(text, ',')) {
    double v = 0.0;
    if (!ParseDouble(part, &v)) return false;
    out->push_back(v);
  }
  return !out->empty() && out->size() <= 9;
}

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.size() >= prefix.size() && text.substr(0, prefix.size()) == prefix;
}

Error ReportError(std::string_view line, const std::string& what) {
  std::string shown(line.substr(0, 80));
  for (char& c : shown) {
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  }
  return MakeError(ErrorCode::kParseError, "status report '" + shown + "': " + what);
}

}  // namespace

Expected<StatusReport> ParseStatusReport(std::string_view line) {
  if (!line.empty() && line.front() == '<') {
    if (line.back() != '>') return ReportError(line, "missing '>'");
    line = line.substr(1, line.size() - 2);
  }
  if (line.empty()) return ReportError(line, "empty");
  const auto fields = Split(line, '|');
  StatusReport report;
  // Machine state, with an optional ":substate".
  const std::string_view state_field = fields[0];
  report.state_text = std::string(state_field);
  const size_t colon = state_field.find(':');
  report.state = ParseMachineState(state_field.substr(0, colon));
  if (report.state == MachineState::kUnknown) {
    return ReportError(line, "unknown machine state '" + std::string(state_field) + "'");
  }
  if (colon != std::string_view::npos) {
    long sub = 0;
    if (!ParseInt(state_field.substr(colon + 1), &sub) || sub < 0 || sub > 99) {
      return ReportError(line, "bad substate");
    }
    report.substate = static_cast<int>(sub);
  }
  bool has_position = false;
  for (size_t i = 1; i < fields.size(); ++i) {
    const std::string_view field = fields[i];
    const size_t sep = field.find(':');
    if (sep == std::string_view::npos || sep == 0) {
      return ReportError(line, "field '" + std::string(field) + "' has no name");
    }
    const std::string_view name = field.substr(0, sep);
    const std::string_view value = field.substr(sep + 1);
    if (name == "MPos" || name == "WPos" || name == "WCO") {
      std::vector<double> values;
      if (!ParseNumberList(value, &values)) return ReportError(line, "bad " + std::string(name));
      if (name == "MPos") report.mpos = std::move(values);
      if (name == "WPos") report.wpos = std::move(values);
      if (name == "WCO") report.wco = std::move(values);
      has_position = has_position || name != "WCO";
    } else if (name == "FS" || name == "F") {
      std::vector<double> values;
      if (!ParseNumberList(value, &values) || values.size() != (name == "FS" ? 2u : 1u)) {
        return ReportError(line, "bad " + std::string(name));
      }
      report.feed = values[0];
      if (values.size() > 1) report.spindle = values[1];
    } else if (name == "Bf") {
      std::vector<double> values;
      // Bounded as in [OPT:]: a garbled count must not overflow the int it is stored in.
      if (!ParseNumberList(value, &values) || values.size() != 2 || values[0] < 0 ||
          values[0] >= 10000 || values[1] < 0 || values[1] > (1 << 20)) {
        return ReportError(line, "bad Bf");
      }
      report.planner_free = static_cast<int>(values[0]);
      report.rx_free = static_cast<int>(values[1]);
    } else if (name == "Ln") {
      long n = 0;
      if (!ParseInt(value, &n) || n < 0) return ReportError(line, "bad Ln");
      report.line_number = n;
    } else if (name == "Pn") {
      for (char c : value) {
        if (!std::isalpha(static_cast<unsigned char>(c))) return ReportError(line, "bad Pn");
      }
      report.pins = std::string(value);
      report.has_pins = !value.empty();
    } else if (name == "Ov") {
      std::vector<double> values;
      if (!ParseNumberList(value, &values) || values.size() != 3) return ReportError(line, "bad Ov");
      std::array<int, 3> ov{};
      for (int k = 0; k < 3; ++k) {
        if (values[k] < 0 || values[k] > 1000) return ReportError(line, "bad Ov");
        ov[k] = static_cast<int>(values[k]);
      }
      report.overrides = ov;
    } else if (name == "A") {
      for (char c : value) {
        if (!std::isalpha(static_cast<unsigned char>(c))) return ReportError(line, "bad A");
      }
      report.accessories = std::string(value);
    } else {
      report.other_fields.emplace_back(std::string(name), std::string(value));
    }
  }
  if (!has_position) return ReportError(line, "no MPos or WPos");
  return report;
}

std::optional<Banner> ParseBanner(std::string_view line) {
  // "<firmware> <major>.<minor><letter> [... help ...]": the firmware word starts with "Grbl".
  if (!StartsWith(line, "Grbl")) return std::nullopt;
  const size_t space = line.find(' ');
  if (space == std::string_view::npos) return std::nullopt;
  const std::string_view firmware = line.substr(0, space);
  if (firmware != "Grbl" && firmware != "GrblHAL" && firmware != "grblHAL") return std::nullopt;
  if (line.find('[') == std::string_view::npos || line.back() != ']') return std::nullopt;
  size_t i = space + 1;
  auto digits = [&](int* out) {
    const size_t start = i;
    long v = 0;
    while (i < line.size() && std::isdigit(static_cast<unsigned char>(line[i])) && i - start < 4) {
      v = v * 10 + (line[i] - '0');
      ++i;
    }
    *out = static_cast<int>(v);
    return i > start;
  };
  Banner b;
  if (!digits(&b.major) || i >= line.size() || line[i] != '.') return std::nullopt;
  ++i;
  if (!digits(&b.minor)) return std::nullopt;
  if (i < line.size() && std::islower(static_cast<unsigned char>(line[i]))) b.revision = line[i++];
  // FluidNC writes "Grbl 3.7 [FluidNC v3.7.8 ...]", with more dotted parts possible.
  while (i < line.size() && (line[i] == '.' || std::isdigit(static_cast<unsigned char>(line[i])))) ++i;
  if (i >= line.size() || line[i] != ' ') return std::nullopt;
  b.firmware = std::string(firmware);
  b.text = std::string(line);
  return b;
}

const char* MessageKindName(MessageKind kind) {
  switch (kind) {
    case MessageKind::kEmpty: return "empty";
    case MessageKind::kOk: return "ok";
    case MessageKind::kError: return "error";
    case MessageKind::kAlarm: return "alarm";
    case MessageKind::kStatus: return "status";
    case MessageKind::kBanner: return "banner";
    case MessageKind::kFeedback: return "feedback";
    case MessageKind::kParserState: return "parser state";
    case MessageKind::kHelp: return "help";
    case MessageKind::kParameter: return "parameter";
    case MessageKind::kVersion: return "version";
    case MessageKind::kOptions: return "options";
    case MessageKind::kEcho: return "echo";
    case MessageKind::kBracketOther: return "message";
    case MessageKind::kSetting: return "setting";
    case MessageKind::kStartupLine: return "startup line";
    case MessageKind::kStartupRun: return "startup run";
    case MessageKind::kUnknown: return "unknown";
  }
  return "unknown";
}

namespace {

bool ParseCode(std::string_view text, int* code) {
  long value = 0;
  if (!ParseInt(text, &value) || value < 0 || value > 100000) return false;
  *code = static_cast<int>(value);
  return true;
}

void ParseBracket(std::string_view inner, Message& m) {
  const size_t colon = inner.find(':');
  if (colon == std::string_view::npos) {
    m.kind = MessageKind::kBracketOther;
    m.text = std::string(inner);
    return;
  }
  const std::string_view name = inner.substr(0, colon);
  const std::string_view payload = inner.substr(colon + 1);
  m.name = std::string(name);
  m.text = std::string(payload);
  if (name == "MSG") {
    m.kind = MessageKind::kFeedback;
  } else if (name == "GC") {
    m.kind = MessageKind::kParserState;
  } else if (name == "HLP") {
    m.kind = MessageKind::kHelp;
  } else if (name == "VER") {
    m.kind = MessageKind::kVersion;
  } else if (name == "echo") {
    m.kind = MessageKind::kEcho;
  } else if (name == "OPT") {
    m.kind = MessageKind::kOptions;
    // "[OPT:V,15,128]": option letters, planner blocks, RX buffer bytes (1.1f and later).
    const auto parts = Split(payload, ',');
    long blocks = 0;
    long rx = 0;
    if (parts.size() >= 3 && ParseInt(parts[1], &blocks) && ParseInt(parts[2], &rx) && blocks > 0 &&
        blocks < 10000 && rx >= 16 && rx <= 1 << 20) {
      m.option_planner_blocks = static_cast<int>(blocks);
      m.option_rx_bytes = static_cast<int>(rx);
    }
  } else if (name == "G54" || name == "G55" || name == "G56" || name == "G57" || name == "G58" ||
             name == "G59" || name == "G28" || name == "G30" || name == "G92" || name == "TLO" ||
             name == "PRB") {
    std::string_view values = payload;
    if (name == "PRB") {
      const size_t last = payload.rfind(':');
      if (last == std::string_view::npos) {
        m.kind = MessageKind::kBracketOther;
        return;
      }
      m.probe_ok = payload.substr(last + 1) == "1";
      values = payload.substr(0, last);
    }
    if (ParseNumberList(values, &m.values)) {
      m.kind = MessageKind::kParameter;
    } else {
      m.kind = MessageKind::kBracketOther;
    }
  } else {
    m.kind = MessageKind::kBracketOther;
  }
}

}  // namespace

Message ParseLine(std::string_view line) {
  Message m;
  m.raw = std::string(line);
  if (line.empty()) {
    m.kind = MessageKind::kEmpty;
    return m;
  }
  if (line == "ok") {
    m.kind = MessageKind::kOk;
    return m;
  }
  if (StartsWith(line, "error:")) {
    if (ParseCode(line.substr(6), &m.code)) {
      m.kind = MessageKind::kError;
    } else {
      m.text = m.raw;  // grbl 0.9 text errors or noise: still an error for the sent line
      m.kind = MessageKind::kError;
      m.code = -1;
    }
    return m;
  }
  if (StartsWith(line, "ALARM:")) {
    if (ParseCode(line.substr(6), &m.code)) {
      m.kind = MessageKind::kAlarm;
      return m;
    }
    m.kind = MessageKind::kUnknown;
    m.text = m.raw;
    return m;
  }
  if (line.front() == '<') {
    auto status = ParseStatusReport(line);
    if (status.ok()) {
      m.kind = MessageKind::kStatus;
      m.status = std::move(status).value();
    } else {
      m.kind = MessageKind::kUnknown;
      m.text = status.error().message;
    }
    return m;
  }
  if (line.front() == '[' && line.back() == ']' && line.size() >= 2) {
    ParseBracket(line.substr(1, line.size() - 2), m);
    return m;
  }
  if (line.front() == '>') {
    // ">G54G20:ok" or ">G54G20:error:7"
    const size_t err = line.rfind(":error:");
    if (err != std::string_view::npos && ParseCode(line.substr(err + 7), &m.code)) {
      m.kind = MessageKind::kStartupRun;
      m.text = std::string(line.substr(1, err - 1));
      return m;
    }
    if (line.size() >= 4 && line.substr(line.size() - 3) == ":ok") {
      m.kind = MessageKind::kStartupRun;
      m.text = std::string(line.substr(1, line.size() - 4));
      return m;
    }
    m.kind = MessageKind::kUnknown;
    m.text = m.raw;
    return m;
  }
  if (line.front() == '$') {
    const size_t eq = line.find('=');
    if (eq != std::string_view::npos) {
      const std::string_view key = line.substr(1, eq - 1);
      int id = 0;
      if (StartsWith(key, "N") && ParseCode(key.substr(1), &id)) {
        m.kind = MessageKind::kStartupLine;
        m.setting_id = id;
        m.text = std::string(line.substr(eq + 1));
        return m;
      }
      if (ParseCode(key, &id)) {
        m.kind = MessageKind::kSetting;
        m.setting_id = id;
        m.text = std::string(line.substr(eq + 1));
        return m;
      }
    }
    m.kind = MessageKind::kUnknown;
    m.text = m.raw;
    return m;
  }
  if (auto banner = ParseBanner(line)) {
    m.kind = MessageKind::kBanner;
    m.banner = *banner;
    return m;
  }
  m.kind = MessageKind::kUnknown;
  m.text = m.raw;
  return m;
}

void LineAssembler::Feed(std::string_view bytes, std::vector<std::string>& lines) {
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\n' || c == '\r') {
      // CR LF (and LF CR) is one line end; a lone CR or LF also ends a line.
      const bool pair = (c == '\n' && last_was_cr_);
      last_was_cr_ = c == '\r';
      if (pair) continue;
      lines.push_back(partial_);
      partial_.clear();
      continue;
    }
    last_was_cr_ = false;
    if (c < 0x20 || c >= 0x7F) {
      ++dropped_;
      continue;
    }
    partial_.push_back(ch);
    if (partial_.size() >= max_line_length_) {
      lines.push_back(partial_);
      partial_.clear();
    }
  }
}

Expected<PreparedLine> PrepareLine(std::string_view line, size_t max_length) {
  PreparedLine out;
  bool in_paren = false;
  const bool system_command = [&] {
    for (char c : line) {
      if (c == ' ' || c == '\t') continue;
      return c == '$';
    }
    return false;
  }();
  for (size_t i = 0; i < line.size(); ++i) {
    const auto c = static_cast<unsigned char>(line[i]);
    if (c == '\r' || c == '\n') {
      if (i + 1 == line.size() || (c == '\r' && i + 2 == line.size() && line[i + 1] == '\n')) break;
      return MakeError(ErrorCode::kInvalidArgument, "line contains an end of line in the middle");
    }
    if (IsRealtimeByte(c) && !in_paren) {
      return MakeError(ErrorCode::kInvalidArgument,
                       std::string("line contains the real-time command character '") +
                           (c < 0x80 ? std::string(1, static_cast<char>(c)) : "0x80+") +
                           "', which the controller would execute immediately");
    }
    if (c >= 0x80 || (c < 0x20 && c != '\t')) {
      return MakeError(ErrorCode::kInvalidArgument, "line contains a control or non-ASCII byte");
    }
    if (in_paren) {
      if (c == ')') in_paren = false;
      continue;  // comment text (may even hold '?' or '!': it is never sent)
    }
    if (c == '(') {
      in_paren = true;
      continue;
    }
    if (c == ';') break;  // comment to the end of the line
    if (c == ' ' || c == '\t') continue;
    out.text.push_back(system_command ? static_cast<char>(c)
                                      : static_cast<char>(std::toupper(c)));
  }
  if (in_paren) return MakeError(ErrorCode::kInvalidArgument, "unclosed '(' comment");
  if (out.text.size() > max_length) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "line has " + std::to_string(out.text.size()) +
                         " characters after cleaning; the controller accepts " +
                         std::to_string(max_length));
  }
  return out;
}

std::string FormatNumber(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  std::string s(buffer);
  if (s.find('.') != std::string::npos) {
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

}  // namespace anthesis::robot::grbl
