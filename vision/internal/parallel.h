// Splitting work between the machine's cores. Uses OpenCV's persistent thread pool
// (cv::parallel_for_), so repeated calls pay no thread start-up. Tasks handed to RunWorkers
// must be independent: the pool may run them one after the other.
#pragma once

#include <algorithm>
#include <functional>
#include <thread>

#include <opencv2/core.hpp>

namespace anthesis::vision::internal {

// Number of workers to use for `requested` threads (0 = all cores), never more than `jobs`.
inline int WorkerCount(int requested, int jobs) {
  int n = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  return std::clamp(n, 1, std::max(jobs, 1));
}

// Runs task(worker) for worker = 0 .. workers-1, in parallel where the pool allows, and waits.
inline void RunWorkers(int workers, const std::function<void(int worker)>& task) {
  if (workers <= 1) {
    task(0);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, workers),
      [&](const cv::Range& range) {
        for (int w = range.start; w < range.end; ++w) task(w);
      },
      workers);
}

// Splits [0, count) into `workers` contiguous chunks and runs body(begin, end, worker) on each.
inline void ParallelRanges(int count, int requested_threads,
                           const std::function<void(int begin, int end, int worker)>& body) {
  const int workers = WorkerCount(requested_threads, count);
  RunWorkers(workers, [&](int w) {
    const int begin = static_cast<int>(static_cast<long>(count) * w / workers);
    const int end = static_cast<int>(static_cast<long>(count) * (w + 1) / workers);
    if (begin < end) body(begin, end, w);
  });
}

// Runs job(j) for j = 0 .. jobs-1 on up to `workers` threads, the jobs handed out one at a time
// (a worker that wakes late takes what is left instead of leaving its fixed half to the
// caller's thread). For short regions split into many independent jobs.
inline void ParallelJobs(int jobs, int workers, const std::function<void(int job)>& job) {
  if (workers <= 1 || jobs <= 1) {
    for (int j = 0; j < jobs; ++j) job(j);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, jobs),
      [&](const cv::Range& range) {
        for (int j = range.start; j < range.end; ++j) job(j);
      },
      jobs);
}

}  // namespace anthesis::vision::internal
