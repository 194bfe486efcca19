#include "gui/script/script_runner.h"

#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

namespace anthesis::gui {

namespace fs = std::filesystem;

namespace {
// An action's verdict comes in the frame it is processed; this many frames without one means
// the Controller never saw it (a bug), not a slow machine.
constexpr int kVerdictFrames = 120;

std::string StepStem(size_t index) {
  char stem[32];
  std::snprintf(stem, sizeof(stem), "step_%03zu", index + 1);
  return stem;
}
}  // namespace

ScriptRunner::ScriptRunner(Script script, fs::path out_dir)
    : script_(std::move(script)), out_dir_(std::move(out_dir)) {}

void ScriptRunner::BeforeFrame(const AppState& state, ActionSink& sink) {
  if (done_ || phase_ != Phase::kStart) return;
  const ScriptStep& step = script_.steps[index_];
  step_clock_.Restart();
  frames_in_step_ = 0;
  detail_.clear();
  phase_ = Phase::kRunning;
  if (step.kind == ScriptStep::Kind::kAction) posted_sequence_ = sink.Post(*step.action);
  if (step.kind == ScriptStep::Kind::kKey) key_events_.emplace_back(step.key, step.key_down);
  (void)state;
}

std::vector<std::pair<int, bool>> ScriptRunner::TakeKeyEvents() {
  std::vector<std::pair<int, bool>> events;
  events.swap(key_events_);
  return events;
}

bool ScriptRunner::WantsDump() const {
  if (done_) return false;
  const auto kind = script_.steps[index_].kind;
  return phase_ == Phase::kSettling ||
         (phase_ == Phase::kRunning && (kind == ScriptStep::Kind::kWaitUntil || kind == ScriptStep::Kind::kExpect));
}

void ScriptRunner::Complete(std::string detail) {
  detail_ = std::move(detail);
  phase_ = Phase::kSettling;
}

void ScriptRunner::Fail(std::string message) {
  const ScriptStep& step = script_.steps[index_];
  error_ = script_.source + ":" + std::to_string(step.line) + ": " + step.text + ": " + message;
  failed_ = true;
  done_ = true;
}

void ScriptRunner::Capture(const std::string& stem, const std::function<nlohmann::json()>& dump,
                           const std::function<cv::Mat()>& screenshot) {
  const cv::Mat image = screenshot();
  if (!image.empty()) cv::imwrite((out_dir_ / (stem + ".png")).string(), image);
  std::ofstream out(out_dir_ / (stem + ".json"));
  out << dump().dump(2) << '\n';
}

void ScriptRunner::AfterFrame(const AppState& state,
                              const std::function<nlohmann::json()>& dump,
                              const std::function<cv::Mat()>& screenshot) {
  if (done_) return;
  const ScriptStep& step = script_.steps[index_];
  ++frames_in_step_;
  if (phase_ == Phase::kSettling) {
    // One more frame has been drawn with the step's effect: capture it.
    const std::string stem = StepStem(index_);
    Capture(stem, dump, screenshot);
    if (step.kind == ScriptStep::Kind::kScreenshot) Capture(step.name, dump, screenshot);
    step_log_.push_back({{"index", index_ + 1},
                         {"line", step.line},
                         {"text", step.text},
                         {"ok", true},
                         {"detail", detail_},
                         {"duration_ms", step_clock_.ElapsedMs()},
                         {"frames", frames_in_step_},
                         {"png", stem + ".png"},
                         {"json", stem + ".json"}});
    ++completed_;
    ++index_;
    phase_ = Phase::kStart;
    if (index_ >= script_.steps.size()) done_ = true;
    return;
  }
  if (phase_ != Phase::kRunning) return;

  switch (step.kind) {
    case ScriptStep::Kind::kAction: {
      for (auto it = state.action_log.rbegin(); it != state.action_log.rend(); ++it) {
        if (it->sequence != posted_sequence_) continue;
        if (it->ok) {
          Complete("accepted");
        } else if (step.tolerate_failure) {
          Complete("rejected (tolerated): " + it->error);
        } else {
          Fail("action rejected: " + it->error);
        }
        break;
      }
      if (phase_ == Phase::kRunning && !done_ && frames_in_step_ > kVerdictFrames) {
        Fail("the action was never processed");
      }
      break;
    }
    case ScriptStep::Kind::kWaitUntil: {
      const ConditionResult result = Evaluate(step.condition, dump());
      if (result.holds) {
        Complete(result.description);
      } else if (step_clock_.ElapsedMs() > step.timeout_s * 1000.0) {
        char timeout[32];
        std::snprintf(timeout, sizeof(timeout), "%.1f", step.timeout_s);
        Fail("timed out after " + std::string(timeout) + " s: " + result.description);
      }
      break;
    }
    case ScriptStep::Kind::kExpect: {
      const ConditionResult result = Evaluate(step.condition, dump());
      if (result.holds) {
        Complete(result.description);
      } else {
        Fail("expectation failed: " + result.description);
      }
      break;
    }
    case ScriptStep::Kind::kWaitFrames:
      if (frames_in_step_ >= step.frames) Complete(std::to_string(frames_in_step_) + " frames");
      break;
    case ScriptStep::Kind::kWaitSeconds:
      if (step_clock_.ElapsedMs() >= step.seconds * 1000.0) Complete("waited");
      break;
    case ScriptStep::Kind::kScreenshot:
      Complete("captured as " + step.name + ".png");
      break;
    case ScriptStep::Kind::kKey:
      Complete(step.key_down ? "key pressed" : "key released");
      break;
  }
  if (failed_) {
    // Keep the evidence of the failing step.
    const std::string stem = StepStem(index_) + "_failed";
    Capture(stem, dump, screenshot);
    step_log_.push_back({{"index", index_ + 1},
                         {"line", step.line},
                         {"text", step.text},
                         {"ok", false},
                         {"detail", error_},
                         {"duration_ms", step_clock_.ElapsedMs()},
                         {"frames", frames_in_step_},
                         {"png", stem + ".png"},
                         {"json", stem + ".json"}});
  }
}

void ScriptRunner::OnQuit() {
  if (done_) return;
  const ScriptStep& step = script_.steps[index_];
  const bool quitting_step = step.action && std::holds_alternative<actions::Quit>(*step.action) &&
                             index_ + 1 == script_.steps.size();
  if (!quitting_step) return;
  step_log_.push_back({{"index", index_ + 1},
                       {"line", step.line},
                       {"text", step.text},
                       {"ok", true},
                       {"detail", "the station closed"},
                       {"duration_ms", step_clock_.ElapsedMs()},
                       {"frames", frames_in_step_}});
  ++completed_;
  ++index_;
  done_ = true;
}

nlohmann::json ScriptRunner::Summary() const {
  return {{"script", script_.source},
          {"steps_total", script_.steps.size()},
          {"steps_completed", completed_},
          {"ok", done_ && !failed_},
          {"error", error_},
          {"steps", step_log_}};
}

}  // namespace anthesis::gui
