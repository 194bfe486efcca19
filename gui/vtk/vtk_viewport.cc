#include "gui/vtk/vtk_viewport.h"

#include <algorithm>

#include "gui/shell/gl.h"

#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkGenericRenderWindowInteractor.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkNew.h>
#include <vtkOpenGLFramebufferObject.h>
#include <vtkProp.h>
#include <vtkPropCollection.h>
#include <vtkRenderer.h>
#include <vtkTextureObject.h>

namespace anthesis::gui {

VtkViewport::VtkViewport() {
  window_ = vtkGenericOpenGLRenderWindow::New();
  window_->SetOwnContext(false);
  window_->SetMultiSamples(0);  // MSAA is costly under a software rasteriser
  window_->SetOffScreenRendering(true);
  window_->SetFrameBlitModeToNoBlit();  // the display framebuffer is our texture
  window_->SetSize(64, 64);

  renderer_ = vtkRenderer::New();
  renderer_->SetBackground(0.13, 0.15, 0.17);
  renderer_->SetBackground2(0.24, 0.27, 0.30);
  renderer_->GradientBackgroundOn();
  window_->AddRenderer(renderer_);

  interactor_ = vtkGenericRenderWindowInteractor::New();
  interactor_->SetRenderWindow(window_);
  vtkNew<vtkInteractorStyleTrackballCamera> style;
  interactor_->SetInteractorStyle(style);
  interactor_->EnableRenderOff();  // the frame loop renders once a frame, not per event
  interactor_->Initialize();
}

VtkViewport::~VtkViewport() {
  if (interactor_) interactor_->Delete();
  if (renderer_) renderer_->Delete();
  if (window_) {
    window_->Finalize();
    window_->Delete();
  }
}

vtkRenderer* VtkViewport::renderer() const { return renderer_; }
vtkCamera* VtkViewport::camera() const { return renderer_->GetActiveCamera(); }

uint64_t VtkViewport::ContentStamp() const {
  // Not the renderer's own MTime: projecting markers (SetWorldPoint) touches it every frame.
  uint64_t stamp = camera()->GetMTime();
  vtkPropCollection* props = renderer_->GetViewProps();
  uint64_t count = 0;
  props->InitTraversal();
  while (vtkProp* prop = props->GetNextProp()) {
    stamp = std::max<uint64_t>(stamp, prop->GetRedrawMTime());
    ++count;
  }
  // MTimes come from one global counter: a new prop is newer than everything before it; a
  // removed one changes the count.
  return stamp * 1024 + (count & 1023);
}

bool VtkViewport::NeedsRender(int width, int height) const {
  width = std::max(width, 16);
  height = std::max(height, 16);
  return !initialised_ || rendered_texture_ == 0 || width != width_ || height != height_ || ContentStamp() != rendered_stamp_;
}

unsigned int VtkViewport::Render(int width, int height) {
  if (!NeedsRender(width, height)) return rendered_texture_;
  width = std::max(width, 16);
  height = std::max(height, 16);
  if (!initialised_) {
    // Adopt the GLFW context that is current on this (the UI) thread.
    if (!window_->InitializeFromCurrentContext()) return 0;
    initialised_ = true;
  }
  if (width != width_ || height != height_) {
    width_ = width;
    height_ = height;
    window_->SetSize(width, height);
    interactor_->UpdateSize(width, height);
  }
  window_->SetIsCurrent(true);
  window_->Render();
  ++renders_;
  unsigned int texture = 0;
  if (vtkOpenGLFramebufferObject* fbo = window_->GetDisplayFramebuffer()) {
    if (vtkTextureObject* colour = fbo->GetColorAttachmentAsTextureObject(0)) {
      texture = colour->GetHandle();
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  rendered_texture_ = texture;
  rendered_stamp_ = ContentStamp();  // after the render, which may touch the camera
  return texture;
}

void VtkViewport::MouseMove(double x, double y, bool ctrl, bool shift) {
  interactor_->SetEventInformationFlipY(static_cast<int>(x), static_cast<int>(y), ctrl, shift);
  interactor_->InvokeEvent(vtkCommand::MouseMoveEvent, nullptr);
}

void VtkViewport::MouseButton(Button button, bool pressed, double x, double y, bool ctrl, bool shift) {
  interactor_->SetEventInformationFlipY(static_cast<int>(x), static_cast<int>(y), ctrl, shift);
  unsigned long event = 0;
  switch (button) {
    case Button::kLeft:
      event = pressed ? vtkCommand::LeftButtonPressEvent : vtkCommand::LeftButtonReleaseEvent;
      break;
    case Button::kMiddle:
      event = pressed ? vtkCommand::MiddleButtonPressEvent : vtkCommand::MiddleButtonReleaseEvent;
      break;
    case Button::kRight:
      event = pressed ? vtkCommand::RightButtonPressEvent : vtkCommand::RightButtonReleaseEvent;
      break;
  }
  interactor_->InvokeEvent(event, nullptr);
}

void VtkViewport::MouseWheel(double steps, double x, double y) {
  interactor_->SetEventInformationFlipY(static_cast<int>(x), static_cast<int>(y), 0, 0);
  const unsigned long event = steps > 0 ? vtkCommand::MouseWheelForwardEvent
                                        : vtkCommand::MouseWheelBackwardEvent;
  const int clicks = std::max(1, static_cast<int>(std::abs(steps) + 0.5));
  for (int i = 0; i < clicks; ++i) interactor_->InvokeEvent(event, nullptr);
}

std::optional<Eigen::Vector2d> VtkViewport::WorldToViewport(const Eigen::Vector3d& point) const {
  if (width_ == 0 || height_ == 0) return std::nullopt;
  renderer_->SetWorldPoint(point.x(), point.y(), point.z(), 1.0);
  renderer_->WorldToDisplay();
  double display[3];
  renderer_->GetDisplayPoint(display);
  if (display[2] < 0.0 || display[2] > 1.0) return std::nullopt;  // behind or beyond the clip
  return Eigen::Vector2d(display[0], static_cast<double>(height_) - display[1]);
}

std::array<double, 3> VtkViewport::CameraPosition() const {
  std::array<double, 3> p{};
  camera()->GetPosition(p.data());
  return p;
}

std::array<double, 3> VtkViewport::CameraFocalPoint() const {
  std::array<double, 3> p{};
  camera()->GetFocalPoint(p.data());
  return p;
}

}  // namespace anthesis::gui
