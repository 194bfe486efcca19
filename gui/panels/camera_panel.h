// The Camera panel: the live frame with the detector's overlay (mask, contours, ellipses,
// pistils, arrows, stamens; ids and scores as crisp text), the depth view of the last view
// pair, the flowers found, and click-to-select.
#pragma once

#include <string>

#include "gui/panels/panel.h"
#include "gui/shell/texture.h"

namespace anthesis::gui {

class CameraPanel : public Panel {
 public:
  PanelInfo info() const override;
  void Draw(PanelContext& context) override;

 private:
  void DrawToolbar(PanelContext& context);
  void DrawFlowerTable(PanelContext& context);

  Texture frame_texture_;
  int64_t uploaded_sequence_ = -1;
  Texture depth_texture_;
  int64_t uploaded_depth_revision_ = -1;
  std::string source_text_;
  bool source_text_initialised_ = false;
  std::string opened_source_;
};

}  // namespace anthesis::gui
