// Chessboard calibration scenes: a printed board in front of a wall (or in the greenhouse), and
// camera poses that see the whole board, so calibration can be tested on rendered views with
// known intrinsics. The board's true corner pixels come with every rendered view
// (ViewTruth::chessboard in renderer.h).
#pragma once

#include <cstdint>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim {

struct ChessboardSceneOptions {
  int inner_cols = 9;        // inner corners along the board's x (OpenCV patternSize.width)
  int inner_rows = 6;        // inner corners along y
  double square_mm = 25.0;   // square side
  double margin_mm = 20.0;   // white border around the squares
  LightPreset light = LightPreset::kLab;  // kLab, or an outdoor preset for a greenhouse board
  bool sensor_noise = true;  // read and shot noise as a real camera has (mild)
  bool blur = false;         // defocus; off by default so corners are as sharp as a good lens
  Status Validate() const;
};

// The board stands upright with the centre of its printed area at world (0, 0, 400) (mm above
// the floor): board x = world X, board y = world -Z (down), board z = world +Y, so a camera on
// the -Y side looking along +Y sees its face. A wall stands 600 mm behind it.
Expected<World> MakeChessboardWorld(const ChessboardSceneOptions& options, uint64_t seed);

struct ChessboardPoseOptions {
  double min_fill = 0.35;      // board width in the image / image width, lower bound
  double max_fill = 0.85;      // upper bound
  double max_tilt_deg = 40.0;  // angle between the board normal and the viewing direction
  double max_roll_deg = 30.0;  // rotation of the camera about its viewing axis
  double margin_px = 12.0;     // every inner corner at least this far inside the image
  int max_attempts = 500;      // rejection-sampling budget
  Status Validate() const;
};

// A camera_from_world pose from which `camera` sees every inner corner of `board`, drawn from
// `seed`: varied distance, tilt, roll and position of the board in the image (for coverage).
Expected<Rigid3> SampleChessboardCameraPose(const calibration::CameraModel& camera,
                                            const ChessboardTarget& board,
                                            const ChessboardPoseOptions& options,
                                            uint64_t seed);

}  // namespace anthesis::robot::sim
