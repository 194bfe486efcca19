// Camera sources for the Camera panel from a source text: "sim" or "sim:CAMERA" (the simulated
// rig's camera, rendered from the gantry's current position), "v4l2:/dev/videoN", "video:PATH",
// "folder:PATH" (with robot/camera_source.h's ?loop&fps=N&size=WxH options), and "board" or
// "board:CAMERA": the rig camera looking at a simulated printed chessboard that an operator
// holds still in one pose after another (for the calibration wizard), and "rigboard" or
// "rigboard:CAMERA": the rig camera looking at a board fixed to the rig (gui/app/rig_board.h),
// rendered from the gantry's current position (for the wizard's camera-to-rig step).
#pragma once

#include <memory>
#include <string>

#include "calibration/base/expected.h"
#include "gui/app/arm_board.h"
#include "gui/app/rig_board.h"
#include "gui/app/sim_world.h"
#include "robot/camera_source.h"
#include "robot/rig_profile.h"

namespace anthesis::gui {

struct SimCameraRequest {
  std::shared_ptr<const robot::RigProfile> profile;
  std::string camera;  // profile camera name; empty = the first
  vision::Species species = vision::Species::kCantaloupe;
  uint64_t seed = 1;
  double fps = 15.0;
  std::shared_ptr<PositionBoard> position;  // where the gantry is, read at every frame
  std::shared_ptr<PositionBoard> arm_joints;  // the arm's DH joints (degrees, keys 1..6)
  // The simulated chessboard of "board" sources.
  int board_cols = 9;
  int board_rows = 6;
  double board_square_mm = 25.0;
  double board_hold_s = 1.6;  // how long each board pose is held
};

// Checks the text without opening anything (fast, on the UI thread).
Status CheckSourceSpec(const std::string& spec);
bool IsSimulatedSpec(const std::string& spec);
bool IsBoardSpec(const std::string& spec);
bool IsRigBoardSpec(const std::string& spec);
// "armboard" or "armboard:CAMERA": the rig camera watching a board clamped on the arm's flange
// (gui/app/arm_board.h), rendered from the gantry's and the arm's current pose (hand-eye step).
bool IsArmBoardSpec(const std::string& spec);
// "stereoboard" or "stereoboard:LEFT,RIGHT": both cameras of the rig's stereo pair in front of
// one held board, side by side in one frame (gui/app/stereo_board_source.h).
bool IsStereoBoardSpec(const std::string& spec);
std::string SimulatedCameraName(const std::string& spec);  // "" for "sim"; "LEFT,RIGHT" for stereoboard
// Whether a frame says where it was taken from (simulated frames do, real cameras do not).
bool FrameHasPose(const robot::Frame& frame);
// Whether a frame was taken at the camera pose whose translation is `expected_mm` (world to
// camera, as Frame::camera_from_world): a simulated frame says so exactly (to 0.05 mm); a real
// camera's frame cannot tell and counts as taken there.
bool FrameTakenAt(const robot::Frame& frame, const Eigen::Vector3d& expected_mm);

// Opens the source (may take a moment: a V4L2 device, a renderer's ray table): call it from a
// worker. `world` is reused when it fits the request, else regenerated into it. A "rigboard"
// source tells where it placed its board through `placed` (when given).
Expected<std::unique_ptr<robot::CameraSource>> OpenFrameSource(const std::string& spec,
                                                               const SimCameraRequest& sim,
                                                               SimWorld* world,
                                                               RigBoardTarget* placed = nullptr,
                                                               ArmBoardTarget* arm_placed = nullptr);

}  // namespace anthesis::gui
