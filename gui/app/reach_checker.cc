#include "gui/app/reach_checker.h"

#include "calibration/base/timing.h"
#include "gui/app/thread_priority.h"

namespace anthesis::gui {

std::vector<MarkerReach> CheckMarkerReach(const PlanningInputs& inputs) {
  std::vector<MarkerReach> out;
  for (const LocatedFlower& f : inputs.flowers) {
    if (!f.located) continue;
    auto plan = PlanFlowerApproachAt(inputs, f.id, inputs.gantry);
    out.push_back({f.id, plan.ok(), plan.ok() ? "reachable" : plan.error().message});
  }
  return out;
}

ReachChecker::ReachChecker(CheckFunction check) : check_(std::move(check)), thread_([this] { Run(); }) {}

ReachChecker::~ReachChecker() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

uint64_t ReachChecker::Submit(PlanningInputs inputs) {
  uint64_t number = 0;
  {
    std::lock_guard lock(mutex_);
    number = ++submitted_;
    pending_.emplace(number, std::move(inputs));
  }
  wake_.notify_one();
  return number;
}

std::optional<ReachResult> ReachChecker::TakeResult() {
  std::lock_guard lock(mutex_);
  std::optional<ReachResult> out = std::move(finished_);
  finished_.reset();
  return out;
}

uint64_t ReachChecker::checks_run() const {
  std::lock_guard lock(mutex_);
  return checks_run_;
}

void ReachChecker::Run() {
  LowerThisThreadPriority();
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || pending_.has_value(); });
    if (stop_) return;
    auto [number, inputs] = std::move(*pending_);
    pending_.reset();
    lock.unlock();
    Stopwatch clock;
    ReachResult result;
    result.request = number;
    result.markers = check_(inputs);
    result.inputs = std::move(inputs);
    result.check_ms = clock.ElapsedMs();
    lock.lock();
    finished_ = std::move(result);
    ++checks_run_;
  }
}

}  // namespace anthesis::gui
