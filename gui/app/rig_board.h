// The simulated chessboard of the camera-to-rig step: a printed board fixed where a rig camera
// sees it, so that moving the gantry moves the board in the image exactly as on the real rig.
// A camera on the carriage sees a board fixed in the gantry frame; a camera fixed to the gantry
// frame (the harvester's binocular head) sees a board clamped on the carriage. The board is
// placed for the gantry position at which the source opens: facing the camera at a slight
// angle, about 45 % of the image wide.
#pragma once

#include "calibration/base/expected.h"
#include "calibration/chessboard.h"
#include "calibration/rigid3.h"
#include "gui/app/rig_geometry.h"
#include "robot/rig_profile.h"

namespace anthesis::gui {

struct RigBoardTarget {
  robot::CameraProfile camera;
  bool board_on_carriage = false;  // the camera is fixed: the board rides on the carriage
  Rigid3 mount_from_world;         // gantry_from_world, or carriage_from_world when on the carriage
  Eigen::Vector3d origin_in_world = Eigen::Vector3d::Zero();  // the board's first inner corner

  // The board origin as the camera-to-rig step wants it (the sim's truth): in gantry
  // coordinates for a fixed board, in carriage coordinates for a board on the carriage.
  Eigen::Vector3d OriginInMount() const { return mount_from_world * origin_in_world; }

  // The chessboard world (robot/sim/chessboard_scene.h) seen from the camera at `position`.
  Rigid3 CameraFromWorld(const AxisPositions& position) const;
};

// Places the board of MakeChessboardWorld (its printed area centred at world (0, 0, 400), face
// towards -Y) for `camera` with the gantry at `at`; `board` gives its printed size.
Expected<RigBoardTarget> PlaceRigBoard(const robot::CameraProfile& camera, const AxisPositions& at,
                                       const calibration::ChessboardSpec& board, double margin_mm = 20.0);

}  // namespace anthesis::gui
