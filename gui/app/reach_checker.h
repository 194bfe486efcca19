// The 3D markers' reachability (one approach plan per located flower) on a worker thread, so the
// UI goes on drawing while it is planned: the Controller submits a PlanningInputs snapshot when
// the rig comes to rest or the flowers change, shows the markers as "checking", and applies a
// result only when it was made from the rig and flowers as they still stand. The latest request
// wins: a request submitted while another is being checked replaces any waiting one.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gui/app/goto_planner.h"

namespace anthesis::gui {

struct MarkerReach {
  int flower_id = -1;
  bool reachable = false;
  std::string note;  // "reachable", or the approach planner's reason
};

// One finished check: what it was made from and the verdict per located flower.
struct ReachResult {
  uint64_t request = 0;  // the Submit() number it answers
  PlanningInputs inputs;
  std::vector<MarkerReach> markers;
  double check_ms = 0.0;  // worker time
};

// The approach planner's verdict for every located flower at the inputs' carriage and arm pose.
std::vector<MarkerReach> CheckMarkerReach(const PlanningInputs& inputs);

class ReachChecker {
 public:
  using CheckFunction = std::function<std::vector<MarkerReach>(const PlanningInputs&)>;
  explicit ReachChecker(CheckFunction check = CheckMarkerReach);
  ~ReachChecker();  // stops after the check in progress (if any) and joins
  ReachChecker(const ReachChecker&) = delete;
  ReachChecker& operator=(const ReachChecker&) = delete;

  // Queues a check and returns its number (1, 2, ...) at once; a request still waiting is
  // dropped (never checked).
  uint64_t Submit(PlanningInputs inputs);
  // The newest finished result not taken yet (older finished ones are dropped), or nothing.
  std::optional<ReachResult> TakeResult();
  uint64_t checks_run() const;  // checks the worker has finished

 private:
  void Run();

  CheckFunction check_;
  mutable std::mutex mutex_;  // guards the fields below; never held during a check
  std::condition_variable wake_;
  bool stop_ = false;
  uint64_t submitted_ = 0;
  std::optional<std::pair<uint64_t, PlanningInputs>> pending_;
  std::optional<ReachResult> finished_;
  uint64_t checks_run_ = 0;
  std::thread thread_;  // last: started after the fields it reads
};

}  // namespace anthesis::gui
