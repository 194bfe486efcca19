#include "gui/app/task_runner.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "gui/app/controller.h"

namespace anthesis::gui {
namespace {

// Pumps until no task is running or the deadline passes; the UI thread's frame loop does the
// same once a frame.
void PumpUntilIdle(TaskRunner& runner, AppState& state) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    runner.Pump(state);
    bool running = false;
    for (const auto& t : state.tasks) running = running || t.status == TaskStatus::kRunning;
    if (!running) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

TEST(TaskRunner, ResultIsAppliedOnThePumpingThread) {
  TaskRunner runner;
  AppState state;
  const auto ui_thread = std::this_thread::get_id();
  std::thread::id worker_thread;
  runner.Start("sum", [&](const Progress& progress) -> Expected<StateUpdate> {
    worker_thread = std::this_thread::get_id();
    progress.Report(0.5, "half");
    return StateUpdate([ui_thread](AppState& s) {
      EXPECT_EQ(std::this_thread::get_id(), ui_thread);
      s.selection.flower_id = 42;
    });
  });
  PumpUntilIdle(runner, state);
  EXPECT_NE(worker_thread, ui_thread);
  EXPECT_EQ(state.selection.flower_id, 42);
  ASSERT_EQ(state.finished_tasks.size(), 1u);
  EXPECT_EQ(state.finished_tasks.back().status, TaskStatus::kDone);
}

TEST(TaskRunner, CancelStopsALongTaskAndFailuresBecomeErrors) {
  TaskRunner runner;
  AppState state;
  const int id = runner.Start("long", [](const Progress& progress) -> Expected<StateUpdate> {
    for (int i = 0; i < 10000; ++i) {
      if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "stopped"};
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return StateUpdate{};
  });
  runner.Start("broken", [](const Progress&) -> Expected<StateUpdate> {
    return Error{ErrorCode::kInvalidArgument, "bad board size"};
  });
  EXPECT_TRUE(runner.IsRunning(id));
  EXPECT_TRUE(runner.Cancel(id));
  PumpUntilIdle(runner, state);
  ASSERT_EQ(state.finished_tasks.size(), 2u);
  bool saw_cancel = false, saw_error = false;
  for (const auto& t : state.finished_tasks) {
    saw_cancel = saw_cancel || (t.name == "long" && t.status == TaskStatus::kCancelled);
    saw_error = saw_error || (t.name == "broken" && t.status == TaskStatus::kFailed && t.error == "bad board size");
  }
  EXPECT_TRUE(saw_cancel);
  EXPECT_TRUE(saw_error);
  bool error_toast = false;
  for (const auto& t : state.toasts) {
    error_toast = error_toast || (t.severity == Severity::kError && t.text.find("bad board size") != std::string::npos);
  }
  EXPECT_TRUE(error_toast);
}

TEST(Controller, VerdictsAreRecordedAndRejectionsAreVisible) {
  AppState state;
  Services services;
  Controller controller(state, {{"scene", "3D Scene", DockArea::kRight, true}, {"log", "Log", DockArea::kBottomRight, true}},
                        services);
  EXPECT_TRUE(controller.Apply(actions::MovePanel{"log", "left"}, 1).ok());
  EXPECT_EQ(state.panels["log"].area, DockArea::kLeft);
  EXPECT_EQ(state.layout.front_panel[DockArea::kLeft], "log");
  EXPECT_FALSE(controller.Apply(actions::ShowPanel{"camrea", true}, 2).ok());
  ASSERT_EQ(state.action_log.size(), 2u);
  EXPECT_FALSE(state.action_log.back().ok);
  ASSERT_FALSE(state.toasts.empty());
  EXPECT_NE(state.toasts.back().text.find("no panel 'camrea'"), std::string::npos);
  EXPECT_FALSE(controller.Apply(actions::SetLayout{0.95, -1.0}).ok());
  EXPECT_FALSE(controller.Apply(actions::SaveSettings{}).ok()) << "no config dir: nothing to save to";
  EXPECT_TRUE(controller.Apply(actions::ShowPanel{"log", false}).ok());
  EXPECT_TRUE(state.layout.front_panel[DockArea::kLeft].empty());
}

TEST(Controller, FrameBenchmarkReportsQuantiles) {
  AppState state;
  Services services;
  Controller controller(state, {}, services);
  ASSERT_TRUE(controller.Apply(actions::RunFrameBenchmark{4}).ok());
  for (double ms : {10.0, 20.0, 30.0, 40.0}) controller.RecordFrame(ms, 1.0, 2.0);
  EXPECT_FALSE(state.benchmark.running);
  EXPECT_EQ(state.benchmark.frames, 4);
  EXPECT_DOUBLE_EQ(state.benchmark.p50_ms, 25.0);
  EXPECT_NEAR(state.benchmark.p95_ms, 38.5, 1e-9);
  EXPECT_DOUBLE_EQ(state.benchmark.scene_p50_ms, 1.0);
}

}  // namespace
}  // namespace anthesis::gui

namespace anthesis::gui {
namespace {

TEST(Controller, ClickSelectsTheFlowerUnderTheCursor) {
  AppState state;
  Services services;
  Controller controller(state, {}, services);
  EXPECT_FALSE(controller.Apply(actions::SelectFlowerAt{10, 10}).ok()) << "nothing detected yet";
  auto detections = std::make_shared<vision::DetectionResult>();
  vision::FlowerDetection a;
  a.id = 1;
  a.contour = {{100, 100}, {140, 100}, {140, 140}, {100, 140}};
  vision::FlowerDetection b;
  b.id = 2;
  b.contour = {{200, 50}, {260, 50}, {260, 90}, {200, 90}};
  detections->flowers = {a, b};
  auto snapshot = std::make_shared<CameraSnapshot>();
  snapshot->detections = detections;
  state.camera.latest = snapshot;
  ASSERT_TRUE(controller.Apply(actions::SelectFlowerAt{120, 120}).ok());
  EXPECT_EQ(state.selection.flower_id, 1);
  ASSERT_TRUE(controller.Apply(actions::SelectFlowerAt{230, 70}).ok());
  EXPECT_EQ(state.selection.flower_id, 2);
  ASSERT_TRUE(controller.Apply(actions::SelectFlowerAt{263, 70}).ok());
  EXPECT_EQ(state.selection.flower_id, 2) << "a click just outside an outline still selects it";
  ASSERT_TRUE(controller.Apply(actions::SelectFlowerAt{400, 400}).ok());
  EXPECT_EQ(state.selection.flower_id, -1) << "a click on nothing clears the selection";
}

}  // namespace
}  // namespace anthesis::gui
