#include "gui/station.h"

#include <imgui.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>


#include "calibration/base/timing.h"
#include "gui/app/action_queue.h"
#include "gui/app/app_state.h"
#include "gui/app/controller.h"
#include "gui/app/persistence.h"
#include "gui/app/services.h"
#include "gui/panels/panel_registry.h"
#include "gui/script/script.h"
#include "gui/script/script_runner.h"
#include "gui/shell/dock_layout.h"
#include "gui/shell/shell_widgets.h"
#include "gui/shell/window.h"
#include "robot/rig_profile.h"

namespace anthesis::gui {

namespace fs = std::filesystem;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;

// CPU time this thread has used (ms): beside the wall-clock frame time, what the frame cost
// and how long it waited for a core.
double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}
constexpr int kExitBadInput = 2;

int BadInput(const std::string& message) {
  std::cerr << "anthesis: error: " << message << std::endl;
  return kExitBadInput;
}

bool ParseSize(const std::string& text, int* width, int* height) {
  int w = 0, h = 0;
  char x = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) return false;
  if (w < 320 || h < 240 || w > 8192 || h > 8192) return false;
  *width = w;
  *height = h;
  return true;
}

// Everything one session of the station owns, in construction order.
class Station {
 public:
  explicit Station(const StationOptions& options) : options_(options), sink_(queue_) {}

  int Run() {
    // Everything that can be checked without a display is checked first.
    std::optional<Script> script;
    if (!options_.script.empty()) {
      auto loaded = LoadScript(options_.script);
      if (!loaded.ok()) return BadInput(loaded.error().message);
      script = std::move(loaded).value();
    }
    if (options_.bench_frames < 0 || options_.bench_frames > 100000) {
      return BadInput("--frames must be within [0, 100000]");
    }
    if (options_.offscreen && options_.out_dir.empty()) {
      return BadInput("--offscreen needs --out DIR for its screenshots and state dumps");
    }
    if (!options_.offscreen && options_.bench_frames > 0 && options_.out_dir.empty()) {
      return BadInput("--frames needs --out DIR for its summary.json");
    }
    // The simulated pollinating rig unless a profile is named.
    const std::string rig_name = options_.rig_profile.empty() ? "pollinator" : options_.rig_profile;
    auto rig = robot::LoadRigProfile(robot::RigProfilePath(rig_name));
    if (!rig.ok()) return BadInput(rig.error().message);
    auto rig_profile = std::make_shared<const robot::RigProfile>(std::move(rig).value());
    if (options_.timeout_s <= 0.0) return BadInput("--timeout must be positive");
    if (!(options_.sim_speed > 0.0 && options_.sim_speed <= 1000.0)) {
      return BadInput("--sim-speed must be within (0, 1000]");
    }
    services_.sim_time_scale = options_.sim_speed;
    WindowPlacement placement;
    if (options_.offscreen) {
      placement.width = 1280;
      placement.height = 800;
    }
    if (!options_.size.empty() && !ParseSize(options_.size, &placement.width, &placement.height)) {
      return BadInput("--size expects WxH between 320x240 and 8192x8192, got '" + options_.size + "'");
    }
    if (!options_.out_dir.empty()) {
      std::error_code ec;
      fs::create_directories(options_.out_dir, ec);
      if (!fs::is_directory(options_.out_dir, ec)) {
        return BadInput("cannot create the output folder '" + options_.out_dir + "'");
      }
    }
    // Off-screen runs are reproducible: no settings from the user's folder unless asked.
    if (!options_.config_dir.empty()) {
      state_.config_dir = options_.config_dir;
    } else if (!options_.offscreen) {
      state_.config_dir = DefaultConfigDir().string();
    }
    if (!state_.config_dir.empty() && options_.size.empty() && !options_.offscreen) {
      placement = LoadWindowPlacement(state_.config_dir);
    }

    WindowOptions window_options;
    window_options.hidden = options_.offscreen;
    window_options.vsync = !options_.offscreen;
    window_options.placement = placement;
    if (!state_.config_dir.empty()) window_options.imgui_ini_path = (fs::path(state_.config_dir) / "imgui.ini").string();
    auto window = Window::Create(window_options);
    if (!window.ok()) {
      std::cerr << "anthesis: error: " << window.error().message << std::endl;
      return kExitFailure;
    }
    window_ = std::move(window).value();

    panels_ = CreatePanels();
    const std::vector<PanelInfo> infos = PanelInfos(panels_);
    ResetLayoutState(state_, infos);
    if (!state_.config_dir.empty()) {
      for (const auto& warning : LoadStationIni(state_.config_dir, infos, state_)) {
        state_.Notify(Severity::kWarning, warning);
      }
    }
    controller_ = std::make_unique<Controller>(state_, infos, services_);
    controller_->InstallRig(rig_profile);
    // An operator's session starts with the camera running (the simulated one by default);
    // off-screen scripts open what they test.
    if (!options_.offscreen) sink_.Post(actions::OpenCamera{state_.settings.camera_source});
    state_.Notify(Severity::kInfo,
                  "station started (" + window_->gl_renderer() + ", OpenGL " + window_->gl_version() + ")", false);

    if (options_.offscreen || script) {
      if (!script) script = Script{"(no script)", {}};
      AppendBenchmarkSteps(*script);
      if (script->steps.empty()) {
        ScriptStep step;
        step.kind = ScriptStep::Kind::kWaitFrames;
        step.frames = 3;
        step.text = "wait_frames 3";
        script->steps.push_back(step);
      }
      runner_ = std::make_unique<ScriptRunner>(std::move(*script), options_.out_dir.empty() ? "." : options_.out_dir);
    }
    const int code = Loop();
    if (!state_.config_dir.empty()) {
      const Status saved = SaveStationIni(state_.config_dir, state_, window_->placement());
      if (!saved.ok()) std::cerr << "anthesis: warning: " << saved.error().message << std::endl;
    }
    return code;
  }

 private:
  void AppendBenchmarkSteps(Script& script) {
    if (options_.bench_frames <= 0) return;
    ScriptStep bench;
    bench.kind = ScriptStep::Kind::kAction;
    bench.action = actions::RunFrameBenchmark{options_.bench_frames};
    bench.text = "bench_frames " + std::to_string(options_.bench_frames) + "  (--frames)";
    script.steps.push_back(bench);
    ScriptStep wait;
    wait.kind = ScriptStep::Kind::kWaitUntil;
    wait.condition = Condition{"benchmark.running", CompareOp::kEqual, "false"};
    wait.timeout_s = kMaxWaitSeconds;
    wait.text = "wait_until benchmark.running == false  (--frames)";
    script.steps.push_back(wait);
  }

  nlohmann::json Dump() const {
    nlohmann::json dump = state_.ToJson();
    dump["ui"] = ui_;
    dump["window"] = {{"width", window_->width()}, {"height", window_->height()}, {"focused", window_->focused()}};
    return dump;
  }

  int Loop() {
    Stopwatch session_clock;
    bool show_help = false;
    bool was_focused = window_->focused();
    DockLayout layout;
    KeyboardJog keyboard_jog;
    const std::vector<PanelInfo> infos = PanelInfos(panels_);
    while (true) {
      Stopwatch frame_clock;
      const double cpu_at_start_ms = ThreadCpuMs();
      window_->PollEvents();
      state_.clock_s = session_clock.ElapsedMs() / 1000.0;
      if (window_->ShouldClose()) state_.quit_requested = true;

      // Losing the focus is the dead-man's "hands off": every jog stops.
      const bool focused = window_->focused();
      if (was_focused && !focused) sink_.Post(actions::WindowFocus{false});
      if (!was_focused && focused) sink_.Post(actions::WindowFocus{true});
      was_focused = focused;

      FrameTiming timing;
      controller_->Update();
      if (runner_) runner_->BeforeFrame(state_, sink_);
      controller_->Process(queue_.DrainAll());
      window_->UpdateScale(state_.settings.ui_scale);

      if (runner_) {
        // Script keys go where the GLFW callbacks put real ones.
        ImGuiIO& io = ImGui::GetIO();
        for (const auto& [key, down] : runner_->TakeKeyEvents()) {
          if (key >= 0 && key < static_cast<int>(IM_ARRAYSIZE(io.KeysDown))) io.KeysDown[key] = down;
          if (key == 340) io.KeyShift = down;
          if (key == 341) io.KeyCtrl = down;
          if (key == 342) io.KeyAlt = down;
        }
      }
      timing.update_ms = frame_clock.ElapsedMs();
      Stopwatch ui_clock;
      double scene_ms = 0.0;
      ui_ = nlohmann::json::object();
      window_->BeginFrame();
      PanelContext context{state_, sink_, ui_, window_->fonts(), scene_ms};
      HandleShortcuts(context, infos, &show_help);
      keyboard_jog.Handle(context);
      const float menu_height = DrawMenuBar(context, infos, &show_help);
      const float status_height = DrawStatusBar(context);
      layout.Draw(context, panels_, menu_height, status_height);
      DrawToasts(context, menu_height);
      DrawHelpWindow(context, &show_help);
      window_->RenderUi();
      timing.scene_ms = scene_ms;
      timing.build_ms = ui_clock.ElapsedMs() - scene_ms;
      Stopwatch draw_clock;
      window_->DrawUi();
      if (options_.offscreen) window_->Finish();  // honest frame times under llvmpipe
      timing.draw_ms = draw_clock.ElapsedMs();
      timing.vertices = window_->last_vertices();
      timing.draw_commands = window_->last_draw_commands();

      if (runner_) {
        runner_->AfterFrame(state_, [this] { return Dump(); }, [this] { return window_->ReadPixels(); });
      }
      Stopwatch swap_clock;
      window_->Swap();
      timing.swap_ms = swap_clock.ElapsedMs();
      if (state_.save_requested) {
        state_.save_requested = false;
        const Status saved = SaveStationIni(state_.config_dir, state_, window_->placement());
        if (saved.ok()) {
          state_.Notify(Severity::kInfo, "settings saved to " + StationIniPath(state_.config_dir).string(), false);
        } else {
          state_.Notify(Severity::kError, saved.error().message);
        }
      }
      timing.frame_ms = frame_clock.ElapsedMs();
      timing.cpu_ms = ThreadCpuMs() - cpu_at_start_ms;
      controller_->RecordFrame(timing);

      if (runner_ && runner_->done()) return FinishScript();
      if (state_.quit_requested) {
        if (!runner_) return kExitOk;
        runner_->OnQuit();
        return FinishScript();
      }
      if (options_.offscreen && state_.clock_s > options_.timeout_s) {
        std::cerr << "anthesis: error: off-screen session exceeded --timeout " << options_.timeout_s << " s"
                  << std::endl;
        WriteSummary("exceeded --timeout");
        return kExitFailure;
      }
    }
  }

  void WriteSummary(const std::string& extra_error) {
    if (options_.out_dir.empty()) return;
    nlohmann::json summary = runner_ ? runner_->Summary() : nlohmann::json::object();
    if (!extra_error.empty()) {
      summary["ok"] = false;
      summary["error"] = extra_error;
    }
    const FrameBenchmark& b = state_.benchmark;
    summary["benchmark"] = {{"frames", b.frames},
                            {"p50_ms", b.p50_ms},
                            {"p95_ms", b.p95_ms},
                            {"max_ms", b.max_ms},
                            {"mean_fps", b.mean_fps},
                            {"scene_p50_ms", b.scene_p50_ms},
                            {"ui_p50_ms", b.ui_p50_ms},
                            {"camera_fps", b.camera_fps},
                            {"vertices_p50", b.vertices_p50},
                            {"draw_commands_p50", b.draw_commands_p50},
                            {"load_at_start", b.load_at_start},
                            {"load_at_end", b.load_at_end}};
    for (const auto& [name, q] : b.stages) {
      summary["benchmark"]["stages"][name] = {{"p50_ms", q.p50_ms}, {"p95_ms", q.p95_ms}, {"max_ms", q.max_ms}};
    }
    summary["window"] = {{"width", window_->width()}, {"height", window_->height()}};
    summary["gl_renderer"] = window_->gl_renderer();
    summary["gl_version"] = window_->gl_version();
    summary["frames_drawn"] = state_.frame.frame_count;
    summary["session_s"] = state_.clock_s;
    std::ofstream out(fs::path(options_.out_dir) / "summary.json");
    out << summary.dump(2) << '\n';
  }

  int FinishScript() {
    WriteSummary("");
    if (runner_->failed()) {
      std::cerr << "anthesis: script failed: " << runner_->error() << std::endl;
      return kExitFailure;
    }
    if (!runner_->done()) {
      std::cerr << "anthesis: script stopped: the station was closed after " << runner_->steps_completed()
                << " step(s)" << std::endl;
      return kExitFailure;
    }
    std::cout << "anthesis: script ok: " << runner_->steps_completed() << " step(s), output in "
              << options_.out_dir << std::endl;
    if (state_.benchmark.frames > 0) {
      const FrameBenchmark& b = state_.benchmark;
      std::printf("anthesis: frame time over %d frames: p50 %.2f ms, p95 %.2f ms, %.1f fps (3D view p50 %.2f ms), "
                  "camera %.1f fps, load %s -> %s, %d vertices / %d draw commands a frame\n",
                  b.frames, b.p50_ms, b.p95_ms, b.mean_fps, b.scene_p50_ms, b.camera_fps, b.load_at_start.c_str(),
                  b.load_at_end.c_str(), b.vertices_p50, b.draw_commands_p50);
      for (const auto& [name, q] : b.stages) {
        std::printf("anthesis:   %-6s p50 %6.2f  p95 %6.2f  max %6.2f ms\n", name.c_str(), q.p50_ms, q.p95_ms, q.max_ms);
      }
    }
    return kExitOk;
  }

  StationOptions options_;
  AppState state_;
  ConcurrentQueue<QueuedAction> queue_;
  ActionSink sink_;
  std::unique_ptr<Window> window_;
  Services services_;  // after the window: workers stop before the GL context goes
  std::vector<std::unique_ptr<Panel>> panels_;
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<ScriptRunner> runner_;
  nlohmann::json ui_ = nlohmann::json::object();
};

}  // namespace

void AddStationOptions(CLI::App& app, StationOptions& options) {
  app.add_flag("--offscreen", options.offscreen,
               "Run the station in a hidden window (needs a display, e.g. Xvfb) with --script and --out");
  app.add_option("--script", options.script, "Script of actions to run (docs/gui.md)");
  app.add_option("--out", options.out_dir, "Folder for screenshots, state dumps and summary.json");
  app.add_option("--frames", options.bench_frames,
                 "After the script, time N frames and report p50/p95 in summary.json");
  app.add_option("--rig", options.rig_profile, "Hardware rig profile (default: the simulated rig)");
  app.add_option("--config-dir", options.config_dir,
                 "Settings folder (default ~/.config/anthesis; none off-screen)");
  app.add_option("--size", options.size, "Window size WxH (off-screen default 1280x800)");
  app.add_option("--timeout", options.timeout_s, "Off-screen: fail after this many seconds in all (default 900)");
  app.add_option("--sim-speed", options.sim_speed,
                 "Simulated rig: run the GRBL emulators this many times faster than real time (default 1)");
}

bool AnyStationOption(const CLI::App& app) {
  for (const char* name : {"--offscreen", "--script", "--out", "--frames", "--rig", "--config-dir", "--size",
                           "--timeout", "--sim-speed"}) {
    if (app.count(name) > 0) return true;
  }
  return false;
}

int RunStation(const StationOptions& options) {
  Station station(options);
  return station.Run();
}

}  // namespace anthesis::gui
