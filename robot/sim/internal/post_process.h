// Lens and sensor: depth-dependent defocus, motion blur, veiling glare, vignetting, exposure,
// white balance, shot and read noise, and the sRGB tone curve to 8-bit BGR. Noise comes from a
// counter-based hash of (seed, pixel, channel), so it is the same for any thread count.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "robot/sim/world.h"

namespace anthesis::robot::sim::internal {

// linear_bgr: CV_32FC3 linear radiance; depth_mm: CV_32FC1 (0 = nothing hit, treated as far).
// With effects off only exposure, white balance and the tone curve apply.
cv::Mat DevelopImage(const cv::Mat& linear_bgr, const cv::Mat& depth_mm, const Imaging& imaging,
                     bool effects, uint64_t noise_seed, int threads);

// Channel gains (r, g, b) of light at `kelvin` seen by a camera white-balanced for 5500 K.
Rgb ColorTemperatureGains(double kelvin);

}  // namespace anthesis::robot::sim::internal
