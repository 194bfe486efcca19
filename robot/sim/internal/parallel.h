// A tiny work-sharing loop: `count` independent items over `threads` workers (0 = all cores).
// Items are handed out dynamically; callers keep results per item or per worker and combine
// them in a fixed order, so the outcome never depends on scheduling.
#pragma once

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace anthesis::robot::sim::internal {

inline int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

// fn(item, worker) for item in [0, count); worker in [0, workers).
template <typename Fn>
void ParallelFor(int count, int threads, Fn&& fn) {
  const int workers = std::max(1, std::min(ResolveThreads(threads), count));
  if (workers == 1) {
    for (int i = 0; i < count; ++i) fn(i, 0);
    return;
  }
  std::atomic<int> next{0};
  auto body = [&](int worker) {
    for (int i = next.fetch_add(1); i < count; i = next.fetch_add(1)) fn(i, worker);
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(workers - 1));
  for (int w = 1; w < workers; ++w) pool.emplace_back(body, w);
  body(0);
  for (auto& t : pool) t.join();
}

// Number of workers ParallelFor will use for `count` items.
inline int WorkerCount(int count, int threads) {
  return std::max(1, std::min(ResolveThreads(threads), count));
}

}  // namespace anthesis::robot::sim::internal
