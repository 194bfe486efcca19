#include "gui/app/task_runner.h"

#include "gui/app/thread_priority.h"

#include <exception>

namespace anthesis::gui {

namespace {
constexpr double kFinishedVisibleS = 6.0;  // finished tasks stay in the bars this long
}

TaskRunner::~TaskRunner() {
  std::vector<std::shared_ptr<Task>> tasks;
  {
    std::lock_guard lock(tasks_mutex_);
    tasks = tasks_;
  }
  for (auto& task : tasks) task->cancel = true;
  for (auto& task : tasks) {
    if (task->thread.joinable()) task->thread.join();
  }
}

int TaskRunner::Start(std::string name, TaskBody body, bool cancellable) {
  auto task = std::make_shared<Task>();
  {
    std::lock_guard lock(tasks_mutex_);
    task->id = next_id_++;
    tasks_.push_back(task);
  }
  task->name = std::move(name);
  task->cancellable = cancellable;
  Task* raw = task.get();
  task->thread = std::thread([raw, body = std::move(body)] {
    LowerThisThreadPriority();
    Progress progress(
        [raw](double fraction, std::string_view stage) {
          std::lock_guard lock(raw->mutex);
          raw->fraction = fraction;
          raw->stage = std::string(stage);
        },
        &raw->cancel);
    Expected<StateUpdate> result = Error{ErrorCode::kInternal, "task did not run"};
    try {
      result = body(progress);
    } catch (const std::exception& e) {
      result = Error{ErrorCode::kInternal, std::string("task failed: ") + e.what()};
    }
    {
      std::lock_guard lock(raw->mutex);
      raw->result = std::move(result);
    }
    raw->finished = true;
  });
  return task->id;
}

bool TaskRunner::Cancel(int id) {
  std::lock_guard lock(tasks_mutex_);
  bool any = false;
  for (auto& task : tasks_) {
    if ((id == -1 || task->id == id) && !task->finished && task->cancellable) {
      task->cancel = true;
      any = true;
    }
  }
  return any;
}

bool TaskRunner::IsRunning(int id) const {
  std::lock_guard lock(tasks_mutex_);
  for (const auto& task : tasks_) {
    if (task->id == id) return !task->finished;
  }
  return false;
}

bool TaskRunner::AnyRunning(const std::string& name) const {
  std::lock_guard lock(tasks_mutex_);
  for (const auto& task : tasks_) {
    if (task->name == name && !task->finished) return true;
  }
  return false;
}

void TaskRunner::Pump(AppState& state) {
  std::vector<std::shared_ptr<Task>> tasks;
  {
    std::lock_guard lock(tasks_mutex_);
    tasks = tasks_;
  }
  state.tasks.clear();
  // What the bars show of a task; the caller holds task.mutex (fraction and stage move).
  const auto view_of = [](const Task& task) {
    TaskView view;
    view.id = task.id;
    view.name = task.name;
    view.fraction = task.fraction;
    view.stage = task.stage;
    view.cancellable = task.cancellable;
    view.status = task.applied ? task.status : TaskStatus::kRunning;
    view.error = task.error;
    view.elapsed_s = task.applied ? task.elapsed_s : task.clock.ElapsedMs() / 1000.0;
    view.finished_at_s = task.finished_at_s;
    return view;
  };
  std::vector<int> to_remove;
  for (auto& task : tasks) {
    if (task->finished && !task->applied) {
      if (task->thread.joinable()) task->thread.join();
      task->applied = true;
      task->elapsed_s = task->clock.ElapsedMs() / 1000.0;
      task->finished_at_s = state.clock_s;
      std::lock_guard lock(task->mutex);
      if (task->result.ok()) {
        task->status = TaskStatus::kDone;
        task->fraction = 1.0;
        if (task->result.value()) task->result.value()(state);
      } else if (task->result.error().code == ErrorCode::kCancelled) {
        task->status = TaskStatus::kCancelled;
        state.Notify(Severity::kInfo, task->name + " cancelled");
      } else {
        task->status = TaskStatus::kFailed;
        task->error = task->result.error().message;
        state.Notify(Severity::kError, task->name + " failed: " + task->error);
      }
      state.finished_tasks.push_back(view_of(*task));
      while (state.finished_tasks.size() > 20) state.finished_tasks.pop_front();
    }
    if (task->applied && state.clock_s - task->finished_at_s > kFinishedVisibleS) {
      to_remove.push_back(task->id);
      continue;
    }
    std::lock_guard lock(task->mutex);
    state.tasks.push_back(view_of(*task));
  }
  if (!to_remove.empty()) {
    std::lock_guard lock(tasks_mutex_);
    std::erase_if(tasks_, [&](const std::shared_ptr<Task>& t) {
      return std::find(to_remove.begin(), to_remove.end(), t->id) != to_remove.end();
    });
  }
}

}  // namespace anthesis::gui
