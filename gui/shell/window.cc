#include "gui/shell/window.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "gui/shell/gl.h"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

namespace anthesis::gui {

namespace {

// GLFW reports errors through a C callback with no user pointer; the last one is kept here so
// Create() can say why a window could not be opened.
std::string& LastGlfwError() {
  static std::string error;
  return error;
}

void OnGlfwError(int code, const char* description) {
  LastGlfwError() = std::string(description ? description : "unknown") + " (GLFW error " +
                    std::to_string(code) + ")";
}

// Fonts that Debian's fonts-dejavu-core installs; ImGui's built-in bitmap font otherwise.
constexpr const char* kRegularFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
constexpr const char* kMonoFont = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf";
constexpr float kBaseFontPx = 15.0f;

ImFont* LoadFont(const char* path, float size_px) {
  ImGuiIO& io = ImGui::GetIO();
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    ImFontConfig config;
    config.OversampleH = 2;
    config.OversampleV = 1;
    if (ImFont* font = io.Fonts->AddFontFromFileTTF(path, size_px, &config)) return font;
  }
  ImFontConfig config;
  config.SizePixels = std::max(13.0f, std::round(size_px));
  return io.Fonts->AddFontDefault(&config);
}

void ApplyStyle(float scale) {
  ImGuiStyle style;
  ImGui::StyleColorsDark(&style);
  // Anti-aliased lines as geometry, not sampled from the font atlas: the atlas is sampled
  // nearest (see BeginFrame), which would alias the baked line texture.
  style.AntiAliasedLinesUseTex = false;
  style.WindowRounding = 3.0f;
  style.FrameRounding = 3.0f;
  style.GrabRounding = 3.0f;
  style.TabRounding = 3.0f;
  style.WindowBorderSize = 1.0f;
  style.FramePadding = ImVec2(6.0f, 4.0f);
  style.ItemSpacing = ImVec2(8.0f, 5.0f);
  style.Colors[ImGuiCol_WindowBg] = ImVec4(0.11f, 0.12f, 0.13f, 1.0f);
  style.Colors[ImGuiCol_TitleBgActive] = ImVec4(0.16f, 0.29f, 0.22f, 1.0f);
  style.Colors[ImGuiCol_Tab] = ImVec4(0.16f, 0.20f, 0.18f, 1.0f);
  style.Colors[ImGuiCol_TabActive] = ImVec4(0.22f, 0.42f, 0.30f, 1.0f);
  style.Colors[ImGuiCol_TabHovered] = ImVec4(0.30f, 0.55f, 0.40f, 1.0f);
  style.Colors[ImGuiCol_Button] = ImVec4(0.22f, 0.36f, 0.28f, 1.0f);
  style.Colors[ImGuiCol_ButtonHovered] = ImVec4(0.30f, 0.50f, 0.38f, 1.0f);
  style.Colors[ImGuiCol_ButtonActive] = ImVec4(0.36f, 0.60f, 0.45f, 1.0f);
  style.Colors[ImGuiCol_CheckMark] = ImVec4(0.55f, 0.90f, 0.60f, 1.0f);
  style.Colors[ImGuiCol_PlotHistogram] = ImVec4(0.40f, 0.75f, 0.45f, 1.0f);
  style.ScaleAllSizes(scale);
  ImGui::GetStyle() = style;
}

}  // namespace

Expected<std::unique_ptr<Window>> Window::Create(const WindowOptions& options) {
  // Mesa's software rasteriser (llvmpipe, where there is no GPU) by default splits every frame
  // over rasteriser threads on every core; on a busy 2-core machine the UI thread then waits for
  // threads that compete with the camera renderer and the detector. Rasterising on the UI thread
  // itself measured p95 28 ms against 56 ms (scripts/bench/gui_full_scene.script, load 5-7).
  // Only a default: LP_NUM_THREADS set by the user wins; GPUs ignore it.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  glfwSetErrorCallback(OnGlfwError);
  if (glfwInit() != GLFW_TRUE) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "cannot open the station window: " + LastGlfwError() +
                         " (no display? headless use: `anthesis --offscreen` under Xvfb, or a subcommand)");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, options.hidden ? GLFW_FALSE : GLFW_TRUE);
  glfwWindowHint(GLFW_MAXIMIZED, options.placement.maximized && !options.hidden ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_SCALE_TO_MONITOR, GLFW_TRUE);
  glfwWindowHint(GLFW_DEPTH_BITS, 24);
  glfwWindowHint(GLFW_STENCIL_BITS, 8);

  std::unique_ptr<Window> window(new Window());
  window->window_ = glfwCreateWindow(options.placement.width, options.placement.height,
                                     options.title.c_str(), nullptr, nullptr);
  if (window->window_ == nullptr) {
    const std::string why = LastGlfwError();
    glfwTerminate();
    return MakeError(ErrorCode::kFailedPrecondition,
                     "cannot create an OpenGL 3.3 core window: " + why);
  }
  if (!options.hidden && options.placement.x >= 0 && options.placement.y >= 0) {
    glfwSetWindowPos(window->window_, options.placement.x, options.placement.y);
  }
  glfwMakeContextCurrent(window->window_);
  glfwSwapInterval(options.vsync ? 1 : 0);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  window->imgui_ini_path_ = options.imgui_ini_path;
  io.IniFilename = window->imgui_ini_path_.empty() ? nullptr : window->imgui_ini_path_.c_str();
  io.ConfigFlags |= ImGuiConfigFlags_NavEnableKeyboard;
  io.ConfigWindowsMoveFromTitleBarOnly = true;
  if (!ImGui_ImplGlfw_InitForOpenGL(window->window_, true) || !ImGui_ImplOpenGL3_Init("#version 330 core")) {
    return MakeError(ErrorCode::kFailedPrecondition, "cannot initialise Dear ImGui's GLFW/OpenGL3 backends");
  }
  window->imgui_initialised_ = true;
  window->UpdateScale(0.0);
  return window;
}

Window::~Window() {
  if (imgui_initialised_) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
  }
  if (window_ != nullptr) glfwDestroyWindow(window_);
  glfwTerminate();
}

bool Window::ShouldClose() const { return glfwWindowShouldClose(window_) != 0; }
void Window::RequestClose() { glfwSetWindowShouldClose(window_, GLFW_TRUE); }
void Window::PollEvents() { glfwPollEvents(); }

void Window::UpdateScale(double ui_scale) {
  float scale = static_cast<float>(ui_scale);
  if (scale <= 0.0f) {
    float sx = 1.0f, sy = 1.0f;
    glfwGetWindowContentScale(window_, &sx, &sy);
    scale = std::clamp(std::max(sx, sy), 0.5f, 4.0f);
  }
  if (std::abs(scale - applied_scale_) < 0.01f) return;
  applied_scale_ = scale;
  BuildFonts(scale);
  ApplyStyle(scale);
}

void Window::BuildFonts(float scale) {
  ImGuiIO& io = ImGui::GetIO();
  io.Fonts->Clear();
  fonts_.regular = LoadFont(kRegularFont, kBaseFontPx * scale);
  fonts_.large = LoadFont(kRegularFont, 2.0f * kBaseFontPx * scale);
  fonts_.mono = LoadFont(kMonoFont, kBaseFontPx * scale);
  fonts_.scale = scale;
  io.FontDefault = fonts_.regular;
  io.Fonts->Build();
  // The backend uploads the atlas lazily; drop the old texture so the new one is made.
  ImGui_ImplOpenGL3_DestroyFontsTexture();
  font_texture_filtered_ = 0;  // the new texture may reuse the old one's name
}

void Window::BeginFrame() {
  ImGui_ImplOpenGL3_NewFrame();
  // The font atlas sampled nearest: glyphs sit on whole pixels at 1:1, so text looks the same,
  // and every ImGui pixel (window fills sample the atlas's white texel too) costs llvmpipe
  // one texel fetch instead of four: the UI thread's CPU per frame fell from 18-23 ms to
  // 15-19 ms on the full-scene benchmark (load 11-12).
  {
    const auto font_texture = static_cast<GLuint>(reinterpret_cast<intptr_t>(ImGui::GetIO().Fonts->TexID));
    if (font_texture != 0 && font_texture != font_texture_filtered_) {
      glBindTexture(GL_TEXTURE_2D, font_texture);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glBindTexture(GL_TEXTURE_2D, 0);
      font_texture_filtered_ = font_texture;
    }
  }
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
}

void Window::EndFrame() {
  RenderUi();
  DrawUi();
}

void Window::RenderUi() { ImGui::Render(); }

void Window::DrawUi() {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glViewport(0, 0, w, h);
  glClearColor(0.08f, 0.09f, 0.10f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  ImDrawData* data = ImGui::GetDrawData();
  last_vertices_ = data->TotalVtxCount;
  last_draw_commands_ = 0;
  for (int i = 0; i < data->CmdListsCount; ++i) last_draw_commands_ += data->CmdLists[i]->CmdBuffer.Size;
  ImGui_ImplOpenGL3_RenderDrawData(data);
}

void Window::Swap() { glfwSwapBuffers(window_); }
void Window::Finish() { glFinish(); }

cv::Mat Window::ReadPixels() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  cv::Mat rgba(h, w, CV_8UC4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
  cv::Mat flipped;
  cv::flip(rgba, flipped, 0);  // GL's first row is the bottom one
  cv::Mat bgr;
  cv::cvtColor(flipped, bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

bool Window::focused() const { return glfwGetWindowAttrib(window_, GLFW_FOCUSED) != 0; }

int Window::width() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  return w;
}

int Window::height() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  return h;
}

WindowPlacement Window::placement() const {
  WindowPlacement p;
  glfwGetWindowSize(window_, &p.width, &p.height);
  glfwGetWindowPos(window_, &p.x, &p.y);
  p.maximized = glfwGetWindowAttrib(window_, GLFW_MAXIMIZED) != 0;
  return p;
}

std::string Window::gl_renderer() const {
  const auto* text = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return text ? text : "unknown";
}

std::string Window::gl_version() const {
  const auto* text = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return text ? text : "unknown";
}

}  // namespace anthesis::gui
