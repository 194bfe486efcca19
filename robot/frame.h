// A camera frame as every camera source (real or simulated) yields it.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "calibration/rigid3.h"

namespace anthesis::robot {

// Monotonic time in microseconds since an arbitrary epoch (steady clock).
using TimestampUs = int64_t;
TimestampUs NowUs();

struct Frame {
  cv::Mat image;                 // CV_8UC3 BGR
  TimestampUs timestamp_us = 0;  // when the frame was taken
  Rigid3 camera_from_world;      // camera pose when known (simulated rig, gantry position)
  int64_t sequence = 0;          // increasing per source
};

}  // namespace anthesis::robot
