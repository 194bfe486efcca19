// Off-screen scripts: a line-based list of steps the station runs as if an operator clicked
// (docs/gui.md). A step is an action (the same Action a button posts) or a control
// command: wait_until / expect on the state dump, wait_frames, wait_seconds, screenshot.
// The whole script is parsed and checked before the window opens, so a typo fails fast with
// "FILE:LINE: message" and exit code 2.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibration/base/expected.h"
#include "gui/app/action.h"
#include "gui/script/condition.h"

namespace anthesis::gui {

struct ScriptStep {
  enum class Kind { kAction, kWaitUntil, kExpect, kWaitFrames, kWaitSeconds, kScreenshot, kKey };
  Kind kind = Kind::kAction;
  int line = 0;       // 1-based line in the script
  std::string text;   // the line as written (trimmed)

  std::optional<Action> action;  // kAction
  bool tolerate_failure = false; // `try ACTION`: a rejected action is recorded, not fatal
  Condition condition;           // kWaitUntil, kExpect
  double timeout_s = 10.0;       // kWaitUntil
  int frames = 0;                // kWaitFrames
  double seconds = 0.0;          // kWaitSeconds
  std::string name;              // kScreenshot: NAME.png / NAME.json
  int key = 0;                   // kKey: GLFW key code
  bool key_down = false;         // kKey: pressed (true) or released
};

// GLFW key codes by script name ("Right", "PageUp", "Escape", "F1", "A", "1"...); -1 if unknown.
int ScriptKeyCode(const std::string& name);

struct Script {
  std::string source;  // file name, for messages
  std::vector<ScriptStep> steps;
};

inline constexpr double kMaxWaitSeconds = 600.0;

// Splits a line into tokens: whitespace separates, double quotes group ("a b"), a backslash in
// quotes escapes the next character, `#` outside quotes starts a comment.
Expected<std::vector<std::string>> TokenizeScriptLine(const std::string& line);

Expected<Script> ParseScript(const std::string& text, const std::string& source);
Expected<Script> LoadScript(const std::filesystem::path& path);

}  // namespace anthesis::gui
