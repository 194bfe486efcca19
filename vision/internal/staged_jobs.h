// Work whose jobs are known only after a first step, spread over the cores: e.g. a frame's
// detection, whose regions (the jobs) come out of its segmentation, beside the rectification of
// the pair (a first step without jobs), or two frames' detections whose regions share the cores
// however unequal the frames are.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "vision/internal/parallel.h"

namespace anthesis::vision::internal {

// Runs one task per first step on up to `threads` threads of the pool (0 = all cores): task i
// runs first_steps[i](), which returns how many jobs it makes (0: none), then takes jobs one at a
// time, its own list's first, then the other lists' in order, by run_job(list, job), until no
// job is left. Each job runs exactly once; a list's jobs run only after its first step returned.
// A task waits for another list's first step only when that step is running (so on another
// thread); a list whose step has not started is left to the task that will run it. With one
// thread the tasks run one after the other.
inline void RunStagedJobs(int threads, const std::vector<std::function<int()>>& first_steps,
                          const std::function<void(int list, int job)>& run_job) {
  struct List {
    std::atomic<bool> started{false};
    std::atomic<int> count{-1};  // -1 until the first step returned
    std::atomic<int> next{0};
  };
  const int n = static_cast<int>(first_steps.size());
  std::unique_ptr<List[]> lists(new List[static_cast<size_t>(n)]);
  std::mutex mutex;
  std::condition_variable published;
  auto drain = [&](int i) {
    const int count = lists[i].count.load();
    for (int j = lists[i].next++; j < count; j = lists[i].next++) run_job(i, j);
  };
  RunWorkers(WorkerCount(threads, n), [&](int worker) {
    // Workers may be fewer than lists: each runs every workers-th list's first step.
    const int workers = WorkerCount(threads, n);
    for (int i = worker; i < n; i += workers) {
      lists[i].started = true;
      const int count = first_steps[i]();
      {
        std::lock_guard<std::mutex> lock(mutex);
        lists[i].count = count < 0 ? 0 : count;
      }
      published.notify_all();
      drain(i);
    }
    for (int k = 0; k < n; ++k) {
      if (!lists[k].started) continue;
      if (lists[k].count.load() < 0) {
        std::unique_lock<std::mutex> lock(mutex);
        published.wait(lock, [&] { return lists[k].count.load() >= 0; });
      }
      drain(k);
    }
  });
}

}  // namespace anthesis::vision::internal
