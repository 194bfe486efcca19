#include "robot/frame.h"

#include <chrono>

namespace anthesis::robot {

TimestampUs NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace anthesis::robot
