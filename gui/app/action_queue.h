// Thread-safe FIFO used both ways between the UI thread and the workers: panels, keys and
// scripts push Actions for the Controller; background tasks push results for the UI thread.
// Push never blocks for long (one short lock); the UI thread drains everything once a frame.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <utility>
#include <vector>

#include "gui/app/action.h"

namespace anthesis::gui {

template <typename T>
class ConcurrentQueue {
 public:
  void Push(T item) {
    std::lock_guard lock(mutex_);
    items_.push_back(std::move(item));
  }
  // Everything queued so far, oldest first.
  std::vector<T> DrainAll() {
    std::lock_guard lock(mutex_);
    std::vector<T> out(std::make_move_iterator(items_.begin()), std::make_move_iterator(items_.end()));
    items_.clear();
    return out;
  }
  size_t Size() const {
    std::lock_guard lock(mutex_);
    return items_.size();
  }

 private:
  mutable std::mutex mutex_;
  std::deque<T> items_;
};

// An action with the sequence number its poster can follow (the script runner waits for the
// Controller's verdict on exactly the actions it posted).
struct QueuedAction {
  uint64_t sequence = 0;
  Action action;
};

// Where panels post actions: a thin handle on the queue that numbers them.
class ActionSink {
 public:
  explicit ActionSink(ConcurrentQueue<QueuedAction>& queue) : queue_(queue) {}
  uint64_t Post(Action action) {
    const uint64_t sequence = next_sequence_.fetch_add(1) + 1;
    queue_.Push({sequence, std::move(action)});
    return sequence;
  }

 private:
  ConcurrentQueue<QueuedAction>& queue_;
  std::atomic<uint64_t> next_sequence_{0};
};

}  // namespace anthesis::gui
