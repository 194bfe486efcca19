// Background tasks for long work (a calibration solve, a benchmark, a capture sequence). Each
// task runs on its own thread with a Progress (fraction, stage, cancel flag); when it ends, its
// result comes back to the UI thread as a closure that Pump() applies to the AppState. The UI
// thread never waits on a task.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/base/timing.h"
#include "gui/app/app_state.h"

namespace anthesis::gui {

// What a finished task does to the state, on the UI thread.
using StateUpdate = std::function<void(AppState&)>;
// The task's body, on its own thread. Returns the update to apply or an error (kCancelled when
// it stopped because it was asked to).
using TaskBody = std::function<Expected<StateUpdate>(const Progress&)>;

class TaskRunner {
 public:
  TaskRunner() = default;
  ~TaskRunner();  // cancels every task and joins its thread
  TaskRunner(const TaskRunner&) = delete;
  TaskRunner& operator=(const TaskRunner&) = delete;

  // Starts a task and returns its id.
  int Start(std::string name, TaskBody body, bool cancellable = true);
  // Asks a task (or, with id -1, every task) to stop; false when no such running task.
  bool Cancel(int id);
  bool IsRunning(int id) const;
  bool AnyRunning(const std::string& name) const;

  // UI thread, once a frame: copies progress into state.tasks, applies finished tasks' results
  // (errors become notices), and drops finished tasks from the bars after a few seconds.
  void Pump(AppState& state);

 private:
  struct Task {
    int id = 0;
    std::string name;
    bool cancellable = true;
    std::atomic<bool> cancel{false};
    std::atomic<bool> finished{false};
    Stopwatch clock;
    std::mutex mutex;  // guards the fields below
    double fraction = 0.0;
    std::string stage;
    Expected<StateUpdate> result = Error{ErrorCode::kInternal, "not finished"};
    bool applied = false;
    TaskStatus status = TaskStatus::kRunning;
    std::string error;
    double elapsed_s = 0.0;
    double finished_at_s = 0.0;
    std::thread thread;
  };

  mutable std::mutex tasks_mutex_;
  std::vector<std::shared_ptr<Task>> tasks_;
  int next_id_ = 1;
};

}  // namespace anthesis::gui
