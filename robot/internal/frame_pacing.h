// Frame pacing and image normalisation shared by the camera sources.
#pragma once

#include <algorithm>
#include <chrono>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "robot/frame.h"

namespace anthesis::robot::internal {

// Waits until the frame that is due at *next_due_us (at most `timeout`), then schedules the next
// one 1/fps later. Returns false when the wait would exceed the timeout (the caller reports
// kTimeout). fps <= 0: no pacing.
inline bool PaceFrame(double fps, TimestampUs* next_due_us, std::chrono::milliseconds timeout) {
  if (fps <= 0.0) return true;
  const TimestampUs now = NowUs();
  const TimestampUs due = std::max(*next_due_us, now);
  if (due - now > timeout.count() * 1000) {
    std::this_thread::sleep_for(timeout);
    return false;
  }
  std::this_thread::sleep_for(std::chrono::microseconds(due - now));
  *next_due_us = due + static_cast<TimestampUs>(1e6 / fps);
  return true;
}

// Any 8/16-bit grey, BGR or BGRA image as 8-bit BGR.
inline cv::Mat ToBgr8(const cv::Mat& image) {
  cv::Mat eight = image;
  if (image.depth() == CV_16U) image.convertTo(eight, CV_8U, 1.0 / 257.0);
  if (eight.type() == CV_8UC3) return eight;
  cv::Mat bgr;
  if (eight.type() == CV_8UC1) {
    cv::cvtColor(eight, bgr, cv::COLOR_GRAY2BGR);
  } else if (eight.type() == CV_8UC4) {
    cv::cvtColor(eight, bgr, cv::COLOR_BGRA2BGR);
  }
  return bgr;  // empty for anything else
}

}  // namespace anthesis::robot::internal
