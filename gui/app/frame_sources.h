// Camera sources for the Camera panel from a source text: "sim" (the simulated rig's camera,
// rendered from the gantry's current pose), "v4l2:/dev/videoN", "video:PATH", "folder:PATH".
#pragma once

#include <memory>
#include <string>

#include "calibration/base/expected.h"
#include "gui/app/app_state.h"
#include "gui/app/camera_service.h"

namespace anthesis::gui {

Expected<std::unique_ptr<FrameSource>> MakeFrameSource(const std::string& spec, const AppState& state);

}  // namespace anthesis::gui
