// A VTK renderer drawn inside an ImGui window: a vtkGenericOpenGLRenderWindow shares the GLFW
// context, renders off-screen into its own framebuffers, and its display framebuffer's colour
// texture is shown with ImGui::Image. Mouse input over the image goes to a trackball-camera
// interactor, so the view turns, pans and zooms as in ParaView or RViz.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include <Eigen/Core>

class vtkRenderer;
class vtkCamera;
class vtkGenericOpenGLRenderWindow;
class vtkGenericRenderWindowInteractor;

namespace anthesis::gui {

class VtkViewport {
 public:
  VtkViewport();  // needs the GL context current
  ~VtkViewport();
  VtkViewport(const VtkViewport&) = delete;
  VtkViewport& operator=(const VtkViewport&) = delete;

  vtkRenderer* renderer() const;
  vtkCamera* camera() const;

  // Renders at the given size in pixels and returns the colour texture to draw (GL name), or
  // 0 when nothing could be rendered. Rebinds the default framebuffer afterwards. When neither
  // the size, the camera nor any prop changed since the last render, the last image is
  // returned without rendering (software GL spends most of a frame there).
  unsigned int Render(int width, int height);
  // Whether Render would draw anew (the scene, the camera or the size changed).
  bool NeedsRender(int width, int height) const;
  uint64_t renders() const { return renders_; }
  int width() const { return width_; }
  int height() const { return height_; }

  // Mouse input in viewport pixels, origin at the image's top-left corner.
  enum class Button { kLeft, kMiddle, kRight };
  void MouseMove(double x, double y, bool ctrl, bool shift);
  void MouseButton(Button button, bool pressed, double x, double y, bool ctrl, bool shift);
  void MouseWheel(double steps, double x, double y);

  // Where a world point lands in the last rendered image (top-left origin), if in front of
  // the camera.
  std::optional<Eigen::Vector2d> WorldToViewport(const Eigen::Vector3d& point) const;

  // Reads back the last rendered image's centre pixel (for the state dump's "not blank" check)
  // is done from the screenshot instead; this reports the camera for the dump.
  std::array<double, 3> CameraPosition() const;
  std::array<double, 3> CameraFocalPoint() const;

 private:
  vtkGenericOpenGLRenderWindow* window_ = nullptr;
  vtkGenericRenderWindowInteractor* interactor_ = nullptr;
  vtkRenderer* renderer_ = nullptr;
  // Modification time of everything that changes the image: the camera and the props.
  uint64_t ContentStamp() const;

  int width_ = 0;
  int height_ = 0;
  bool initialised_ = false;
  uint64_t rendered_stamp_ = 0;
  unsigned int rendered_texture_ = 0;
  uint64_t renders_ = 0;
};

}  // namespace anthesis::gui
