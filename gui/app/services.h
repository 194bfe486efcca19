// The workers behind the Controller: background tasks, the camera pipeline, (and, as they are
// added, the machine and calibration services). Owned by the station, used only through the
// Controller so that panels never reach them.
#pragma once

#include "gui/app/camera_service.h"
#include "gui/app/task_runner.h"

namespace anthesis::gui {

struct Services {
  TaskRunner tasks;
  CameraService camera;
};

}  // namespace anthesis::gui
