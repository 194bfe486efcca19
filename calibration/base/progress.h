// Progress reporting and cancellation for long work (solves, benchmarks, runs).
// The worker calls Report() now and then and stops early when Cancelled() is true;
// the caller (a CLI progress bar, a GUI task) supplies the callback and the flag.
#pragma once

#include <atomic>
#include <functional>
#include <string_view>

namespace anthesis {

class Progress {
 public:
  // fraction in [0, 1]; stage is a short human-readable label ("solving", "view 3/20").
  using Callback = std::function<void(double fraction, std::string_view stage)>;

  Progress() = default;
  Progress(Callback callback, const std::atomic<bool>* cancel_flag)
      : callback_(std::move(callback)), cancel_flag_(cancel_flag) {}

  void Report(double fraction, std::string_view stage) const {
    if (callback_) callback_(fraction, stage);
  }
  bool Cancelled() const {
    return cancel_flag_ != nullptr && cancel_flag_->load(std::memory_order_relaxed);
  }

  // The same progress seen by one stage of the work: the stage's fractions [0, 1] map into
  // [from, to] of this one, and cancellation is shared.
  Progress Sub(double from, double to) const {
    Callback parent = callback_;
    return Progress(
        [parent, from, to](double fraction, std::string_view stage) {
          if (parent) parent(from + (to - from) * fraction, stage);
        },
        cancel_flag_);
  }

 private:
  Callback callback_;
  const std::atomic<bool>* cancel_flag_ = nullptr;
};

}  // namespace anthesis
