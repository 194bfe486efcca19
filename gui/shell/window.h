// The station's window: GLFW with an OpenGL 3.3 core context, Dear ImGui on top (GLFW and
// OpenGL3 backends), DPI-aware fonts. Hidden windows (the off-screen mode) render the same way;
// ReadPixels() gives the screenshot of the frame just drawn.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "gui/app/persistence.h"

struct GLFWwindow;
struct ImFont;

namespace anthesis::gui {

struct WindowOptions {
  std::string title = "Anthesis";
  bool hidden = false;      // off-screen mode: never mapped, same rendering
  bool vsync = true;        // off for the off-screen mode and benchmarks
  WindowPlacement placement;
  std::string imgui_ini_path;  // where ImGui keeps floating windows' places; empty = nowhere
};

struct Fonts {
  ImFont* regular = nullptr;
  ImFont* large = nullptr;  // position read-outs, the STOP button
  ImFont* mono = nullptr;   // logs, G-code
  float scale = 1.0f;
};

class Window {
 public:
  // Opens the window or explains why it cannot ("no display: ..." under a missing X server).
  static Expected<std::unique_ptr<Window>> Create(const WindowOptions& options);
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  bool ShouldClose() const;
  void RequestClose();
  void PollEvents();

  // Rebuilds the fonts when the UI scale changed (setting or monitor content scale);
  // `ui_scale` 0 follows the monitor.
  void UpdateScale(double ui_scale);
  const Fonts& fonts() const { return fonts_; }

  void BeginFrame();  // ImGui new frame
  void EndFrame();    // ImGui draw data into the default framebuffer (= RenderUi + DrawUi)
  void RenderUi();    // ImGui::Render: the draw lists (CPU)
  void DrawUi();      // the draw lists through OpenGL into the default framebuffer
  // What the last DrawUi drew: vertices and draw commands (the rasteriser's load).
  int last_vertices() const { return last_vertices_; }
  int last_draw_commands() const { return last_draw_commands_; }
  void Swap();
  // Waits for the GL to finish (honest frame times under a software rasteriser).
  void Finish();

  // The default framebuffer as CV_8UC3 BGR, top row first.
  cv::Mat ReadPixels() const;

  bool focused() const;
  int width() const;   // framebuffer size in pixels
  int height() const;
  WindowPlacement placement() const;
  GLFWwindow* handle() const { return window_; }
  std::string gl_renderer() const;
  std::string gl_version() const;

 private:
  Window() = default;
  void BuildFonts(float scale);

  GLFWwindow* window_ = nullptr;
  Fonts fonts_;
  float applied_scale_ = 0.0f;
  std::string imgui_ini_path_;
  bool imgui_initialised_ = false;
  int last_vertices_ = 0;
  unsigned int font_texture_filtered_ = 0;
  int last_draw_commands_ = 0;
};

}  // namespace anthesis::gui
