// The workers behind the Controller: background tasks, the camera pipeline, (and, as they are
// added, the machine and calibration services). Owned by the station, used only through the
// Controller so that panels never reach them.
#pragma once

#include <memory>
#include <mutex>
#include <optional>

#include "gui/app/calibration_service.h"
#include "gui/app/camera_service.h"
#include "gui/app/machine_service.h"
#include "gui/app/sim_world.h"
#include "gui/app/task_runner.h"

namespace anthesis::gui {

struct Services {
  TaskRunner tasks;
  CameraService camera;
  MachineService machine;
  CalibrationService calibration;
  double sim_time_scale = 1.0;  // the simulated rig's motion speed-up (tests run faster)
  std::shared_ptr<PositionBoard> gantry_position = std::make_shared<PositionBoard>();
  std::shared_ptr<PositionBoard> arm_joints = std::make_shared<PositionBoard>();  // DH degrees, keys 1..6
  std::mutex sim_world_mutex;   // the world is (re)generated on a worker
  SimWorld sim_world;
  // A copy of sim_world.gantry_from_world for the UI thread (which must not wait on the
  // generation lock): where simulated frames' poses sit in the gantry frame.
  std::mutex sim_frame_mutex;
  std::optional<Rigid3> sim_gantry_from_world;
};

}  // namespace anthesis::gui
