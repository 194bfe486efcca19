#include "gui/app/frame_sources.h"

namespace anthesis::gui {

Expected<std::unique_ptr<FrameSource>> MakeFrameSource(const std::string& spec, const AppState& state) {
  (void)state;
  return MakeError(ErrorCode::kUnsupported, "camera source '" + spec + "' is not available in this build");
}

}  // namespace anthesis::gui
