// The simulated stereo rig in front of a board held by an operator: both cameras of the rig's
// stereo pair render the same board pose at the same moment, and the two images arrive side by
// side in one frame (left | right), as side-by-side USB stereo cameras deliver them. The board
// moves to a new pose every hold_s seconds; every pose shows the whole board to both cameras.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"
#include "robot/camera_source.h"
#include "robot/rig_profile.h"
#include "robot/sim_camera_source.h"

namespace anthesis::gui {

struct StereoBoardRequest {
  std::string left;   // profile camera names; empty = the profile's stereo pair
  std::string right;
  int board_cols = 9;
  int board_rows = 6;
  double board_square_mm = 25.0;
  double hold_s = 1.6;
  double fps = 15.0;
  uint64_t seed = 1;
};

// "LEFT,RIGHT" -> the two names; "" -> two empty names (the profile's stereo pair).
Expected<std::pair<std::string, std::string>> ParseStereoCameraNames(const std::string& text);

class StereoBoardSource : public robot::CameraSource {
 public:
  static Expected<std::unique_ptr<StereoBoardSource>> Create(const robot::RigProfile& profile,
                                                             const StereoBoardRequest& request);

  // Both images side by side; camera_from_world is the left camera's.
  Expected<robot::Frame> Next(std::chrono::milliseconds timeout) override;
  std::string Describe() const override;

  const Rigid3& right_from_left() const { return right_from_left_; }  // the rig's true pose (mm)
  size_t pose_count() const { return left_poses_.size(); }

 private:
  StereoBoardSource() = default;

  std::unique_ptr<robot::SimulatedCameraSource> left_;
  std::unique_ptr<robot::SimulatedCameraSource> right_;
  std::vector<Rigid3> left_poses_;  // left camera_from_world of each held pose
  Rigid3 right_from_left_;
  std::string description_;
  double hold_s_ = 1.6;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;  // Next() renders both cameras with one pose
};

}  // namespace anthesis::gui
