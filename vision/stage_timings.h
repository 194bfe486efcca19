// Per-stage wall-clock timings that the segmentation and detection pipelines report.
#pragma once

#include <string>
#include <vector>

namespace anthesis::vision {

struct StageTiming {
  std::string stage;  // short name, e.g. "segment", "pistil"
  double ms = 0.0;    // wall-clock milliseconds spent in the stage
};

using StageTimings = std::vector<StageTiming>;

// Sum of all stages, in milliseconds.
inline double TotalMs(const StageTimings& timings) {
  double total = 0.0;
  for (const auto& t : timings) total += t.ms;
  return total;
}

}  // namespace anthesis::vision
