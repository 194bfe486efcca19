// Runs a Script inside the frame loop, one step at a time and never blocking: an action step
// posts its Action and waits for the Controller's verdict; wait_until polls the state dump each
// frame until its condition holds or its timeout passes. When a step completes, the next frame
// is captured: DIR/step_NNN.png (the window) and DIR/step_NNN.json (the state dump).
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibration/base/timing.h"
#include "gui/app/action_queue.h"
#include "gui/app/app_state.h"
#include "gui/script/script.h"

namespace anthesis::gui {

class ScriptRunner {
 public:
  ScriptRunner(Script script, std::filesystem::path out_dir);

  // Start of a frame, before the Controller applies actions: starts the current step.
  void BeforeFrame(const AppState& state, ActionSink& sink);
  // Key presses and releases the current step injects, for the station to apply to the
  // input state before the next UI frame (GLFW key code, down).
  std::vector<std::pair<int, bool>> TakeKeyEvents();
  // Whether AfterFrame needs the state dump this frame (building it is not free).
  bool WantsDump() const;
  // End of a frame (drawn, not yet swapped): checks the current step and, when a step has
  // settled, writes its screenshot and dump.
  void AfterFrame(const AppState& state,
                  const std::function<nlohmann::json()>& dump,
                  const std::function<cv::Mat()>& screenshot);

  // The station is closing because the script's final `quit` step was applied: that step
  // succeeded (there is no next frame to capture it in).
  void OnQuit();

  bool done() const { return done_; }
  bool failed() const { return failed_; }
  const std::string& error() const { return error_; }
  size_t steps_completed() const { return completed_; }
  nlohmann::json Summary() const;

 private:
  enum class Phase { kStart, kRunning, kSettling };
  void Complete(std::string detail);
  void Fail(std::string message);
  void Capture(const std::string& stem, const std::function<nlohmann::json()>& dump,
               const std::function<cv::Mat()>& screenshot);

  Script script_;
  std::filesystem::path out_dir_;
  size_t index_ = 0;
  Phase phase_ = Phase::kStart;
  uint64_t posted_sequence_ = 0;
  int frames_in_step_ = 0;
  Stopwatch step_clock_;
  std::string detail_;
  bool done_ = false;
  bool failed_ = false;
  std::string error_;
  size_t completed_ = 0;
  nlohmann::json step_log_ = nlohmann::json::array();
  std::vector<std::pair<int, bool>> key_events_;
};

}  // namespace anthesis::gui
