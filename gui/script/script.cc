#include "gui/script/script.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace anthesis::gui {

namespace {

const std::vector<std::string>& ControlCommands() {
  static const std::vector<std::string> names = {"wait_until", "expect", "wait_frames", "wait_seconds",
                                                 "screenshot", "try", "key_down", "key_up"};
  return names;
}

bool IsNamedArgument(const std::string& token, std::string* key, std::string* value) {
  const auto eq = token.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  for (size_t i = 0; i < eq; ++i) {
    const char c = token[i];
    if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) ||
          c == '_')) {
      return false;
    }
  }
  // "a==b" is a comparison, not a named argument.
  if (eq + 1 < token.size() && token[eq + 1] == '=') return false;
  *key = token.substr(0, eq);
  *value = token.substr(eq + 1);
  return true;
}

Expected<double> ParseSeconds(const std::string& text, const std::string& what) {
  char* end = nullptr;
  errno = 0;
  std::string digits = text;
  if (!digits.empty() && digits.back() == 's') digits.pop_back();  // "10s" reads as 10
  const double value = std::strtod(digits.c_str(), &end);
  if (digits.empty() || end != digits.c_str() + digits.size() || !std::isfinite(value) ||
      value < 0.0) {
    return MakeError(ErrorCode::kInvalidArgument,
                     what + " expects a non-negative number of seconds, got '" + text + "'");
  }
  if (value > kMaxWaitSeconds) {
    return MakeError(ErrorCode::kInvalidArgument, what + " is limited to " +
                                                      std::to_string(static_cast<int>(kMaxWaitSeconds)) +
                                                      " s, got " + text);
  }
  return value;
}

Expected<int> ParseCount(const std::string& text, const std::string& what) {
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || value < 0 || value > 1000000) {
    return MakeError(ErrorCode::kInvalidArgument,
                     what + " expects a frame count between 0 and 1000000, got '" + text + "'");
  }
  return static_cast<int>(value);
}

// `PATH OP VALUE [timeout=S]` for wait_until and expect.
Status ParseConditionStep(const std::vector<std::string>& tokens, ScriptStep& step, bool allow_timeout) {
  const std::string& command = tokens[0];
  std::vector<std::string> rest;
  for (size_t i = 1; i < tokens.size(); ++i) {
    std::string key, value;
    if (IsNamedArgument(tokens[i], &key, &value)) {
      if (key != "timeout" || !allow_timeout) {
        return MakeError(ErrorCode::kInvalidArgument, command + " has no parameter '" + key + "'");
      }
      auto seconds = ParseSeconds(value, "timeout");
      if (!seconds.ok()) return seconds.error();
      step.timeout_s = *seconds;
      continue;
    }
    rest.push_back(tokens[i]);
  }
  if (rest.size() != 3) {
    return MakeError(ErrorCode::kInvalidArgument,
                     command + " expects PATH OP VALUE, e.g. '" + command +
                         " rig.gantry.state == Idle'");
  }
  auto op = ParseCompareOp(rest[1]);
  if (!op.ok()) return op.error();
  step.condition = Condition{rest[0], *op, rest[2]};
  return Status::Ok();
}

Status ParseStep(std::vector<std::string> tokens, ScriptStep& step) {
  if (tokens[0] == "try") {
    if (tokens.size() < 2) return MakeError(ErrorCode::kInvalidArgument, "try expects an action");
    step.tolerate_failure = true;
    tokens.erase(tokens.begin());
    if (std::find(ControlCommands().begin(), ControlCommands().end(), tokens[0]) !=
        ControlCommands().end()) {
      return MakeError(ErrorCode::kInvalidArgument, "try applies to actions, not to " + tokens[0]);
    }
  }
  const std::string& command = tokens[0];
  if (command == "wait_until") {
    step.kind = ScriptStep::Kind::kWaitUntil;
    return ParseConditionStep(tokens, step, true);
  }
  if (command == "expect") {
    step.kind = ScriptStep::Kind::kExpect;
    return ParseConditionStep(tokens, step, false);
  }
  if (command == "wait_frames") {
    step.kind = ScriptStep::Kind::kWaitFrames;
    if (tokens.size() != 2) return MakeError(ErrorCode::kInvalidArgument, "wait_frames expects N");
    auto n = ParseCount(tokens[1], "wait_frames");
    if (!n.ok()) return n.error();
    step.frames = *n;
    return Status::Ok();
  }
  if (command == "wait_seconds") {
    step.kind = ScriptStep::Kind::kWaitSeconds;
    if (tokens.size() != 2) return MakeError(ErrorCode::kInvalidArgument, "wait_seconds expects S");
    auto s = ParseSeconds(tokens[1], "wait_seconds");
    if (!s.ok()) return s.error();
    step.seconds = *s;
    return Status::Ok();
  }
  if (command == "key_down" || command == "key_up") {
    step.kind = ScriptStep::Kind::kKey;
    if (tokens.size() != 2) return MakeError(ErrorCode::kInvalidArgument, command + " expects KEY");
    step.key = ScriptKeyCode(tokens[1]);
    if (step.key < 0) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "unknown key '" + tokens[1] + "' (Right, Left, Up, Down, PageUp, PageDown, Escape, Pause, "
                       "Shift, Ctrl, Space, Enter, F1..F12, A..Z, 0..9)");
    }
    step.key_down = command == "key_down";
    return Status::Ok();
  }
  if (command == "screenshot") {
    step.kind = ScriptStep::Kind::kScreenshot;
    if (tokens.size() != 2) return MakeError(ErrorCode::kInvalidArgument, "screenshot expects NAME");
    step.name = tokens[1];
    for (char c : step.name) {
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
        return MakeError(ErrorCode::kInvalidArgument,
                         "screenshot NAME may only hold letters, digits, '_' and '-', got '" +
                             step.name + "'");
      }
    }
    return Status::Ok();
  }
  step.kind = ScriptStep::Kind::kAction;
  ActionArgs args;
  for (size_t i = 1; i < tokens.size(); ++i) {
    std::string key, value;
    if (IsNamedArgument(tokens[i], &key, &value)) {
      args.named.emplace_back(key, value);
    } else if (!args.named.empty()) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "positional argument '" + tokens[i] + "' after key=value arguments");
    } else {
      args.positional.push_back(tokens[i]);
    }
  }
  auto action = MakeAction(command, args);
  if (!action.ok()) {
    if (action.error().code == ErrorCode::kNotFound) {
      // Suggest among actions and control commands alike.
      std::vector<std::string> names = ControlCommands();
      for (const auto& info : ActionCatalogue()) names.push_back(info.name);
      return MakeError(ErrorCode::kInvalidArgument, "unknown command '" + command +
                                                        "' (did you mean '" +
                                                        NearestName(command, names) + "'?)");
    }
    return action.error();
  }
  step.action = std::move(action).value();
  return Status::Ok();
}

}  // namespace

int ScriptKeyCode(const std::string& name) {
  // GLFW's key codes (glfw3.h), written out so the script parser needs no GLFW header.
  static const std::vector<std::pair<std::string, int>> named = {
      {"Space", 32},     {"Escape", 256},   {"Enter", 257},     {"Tab", 258},    {"Backspace", 259},
      {"Right", 262},    {"Left", 263},     {"Down", 264},      {"Up", 265},     {"PageUp", 266},
      {"PageDown", 267}, {"Home", 268},     {"End", 269},       {"Pause", 284},  {"Shift", 340},
      {"Ctrl", 341},     {"Alt", 342},
  };
  for (const auto& [key_name, code] : named) {
    if (key_name == name) return code;
  }
  if (name.size() >= 2 && name[0] == 'F') {
    char* end = nullptr;
    const long n = std::strtol(name.c_str() + 1, &end, 10);
    if (*end == '\0' && n >= 1 && n <= 12) return 290 + static_cast<int>(n) - 1;
  }
  if (name.size() == 1 && ((name[0] >= 'A' && name[0] <= 'Z') || (name[0] >= '0' && name[0] <= '9'))) return name[0];
  return -1;
}

Expected<std::vector<std::string>> TokenizeScriptLine(const std::string& line) {
  std::vector<std::string> tokens;
  std::string current;
  bool in_token = false;
  bool in_quotes = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (in_quotes) {
      if (c == '\\' && i + 1 < line.size()) {
        current += line[++i];
      } else if (c == '"') {
        in_quotes = false;
      } else {
        current += c;
      }
      continue;
    }
    if (c == '#') break;
    if (c == '"') {
      in_quotes = true;
      in_token = true;
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (in_token) tokens.push_back(current);
      current.clear();
      in_token = false;
      continue;
    }
    current += c;
    in_token = true;
  }
  if (in_quotes) return MakeError(ErrorCode::kParseError, "unterminated quoted string");
  if (in_token) tokens.push_back(current);
  return tokens;
}

Expected<Script> ParseScript(const std::string& text, const std::string& source) {
  Script script;
  script.source = source;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find('\0') != std::string::npos) {
      return MakeError(ErrorCode::kParseError,
                       source + ":" + std::to_string(number) + ": binary data in a script");
    }
    auto tokens = TokenizeScriptLine(line);
    if (!tokens.ok()) {
      return MakeError(ErrorCode::kParseError,
                       source + ":" + std::to_string(number) + ": " + tokens.error().message);
    }
    if (tokens->empty()) continue;
    ScriptStep step;
    step.line = number;
    const auto first = line.find_first_not_of(" \t");
    const auto last = line.find_last_not_of(" \t\r");
    step.text = line.substr(first, last - first + 1);
    const Status status = ParseStep(std::move(tokens).value(), step);
    if (!status.ok()) {
      return MakeError(ErrorCode::kParseError,
                       source + ":" + std::to_string(number) + ": " + status.error().message);
    }
    script.steps.push_back(std::move(step));
  }
  for (size_t i = 0; i + 1 < script.steps.size(); ++i) {
    const auto& step = script.steps[i];
    if (step.action && std::holds_alternative<actions::Quit>(*step.action)) {
      return MakeError(ErrorCode::kParseError, source + ":" + std::to_string(step.line) +
                                                   ": quit must be the last step (the steps after it would never run)");
    }
  }
  if (script.steps.empty()) {
    return MakeError(ErrorCode::kParseError, source + ": the script has no steps");
  }
  return script;
}

Expected<Script> LoadScript(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return MakeError(ErrorCode::kNotFound, "script '" + path.string() + "' does not exist");
  }
  if (std::filesystem::is_directory(path, ec)) {
    return MakeError(ErrorCode::kInvalidArgument, "script path " + path.string() + " is a directory, not a script");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kIoError, "cannot read script '" + path.string() + "'");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseScript(text.str(), path.filename().string());
}

}  // namespace anthesis::gui
