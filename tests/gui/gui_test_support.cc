#include "tests/gui/gui_test_support.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <memory>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gui/app/rig_board.h"
#include "robot/sim/chessboard_scene.h"

namespace anthesis::testing {

namespace fs = std::filesystem;

XvfbDisplay::XvfbDisplay() {
  int fds[2];
  if (::pipe(fds) != 0) {
    error_ = "pipe() failed";
    return;
  }
  const pid_t parent = ::getpid();
  pid_ = ::fork();
  if (pid_ < 0) {
    error_ = "fork() failed";
    ::close(fds[0]);
    ::close(fds[1]);
    return;
  }
  if (pid_ == 0) {
    // The server dies with the test process, even if the test crashes.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::close(fds[0]);
    const std::string fd = std::to_string(fds[1]);
    const int devnull = ::open("/dev/null", 0);
    if (devnull >= 0) {
      ::dup2(devnull, STDOUT_FILENO);
      ::dup2(devnull, STDERR_FILENO);
    }
    ::execlp("Xvfb", "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1600x1000x24", "-nolisten", "tcp",
             "-noreset", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  // Xvfb writes its display number and a newline once it accepts connections.
  std::string number;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fds[0], POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) continue;
    char c = 0;
    if (::read(fds[0], &c, 1) != 1) break;
    if (c == '\n') break;
    number += c;
  }
  ::close(fds[0]);
  if (number.empty()) {
    error_ = "Xvfb did not report a display (is the xvfb package installed?)";
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
    return;
  }
  display_ = ":" + number;
}

XvfbDisplay::~XvfbDisplay() {
  if (pid_ > 0) {
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
  }
}

const XvfbDisplay& SharedXvfb() {
  static const auto display = std::make_unique<XvfbDisplay>();
  return *display;
}

fs::path GuiScript(const std::string& file) { return SourceDir() / "tests" / "gui" / "scripts" / file; }

int ReplaceAll(std::string& text, const std::string& from, const std::string& to) {
  int count = 0;
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
    ++count;
  }
  return count;
}

std::string GuiScriptWithSaveDir(const std::string& file, const fs::path& save_dir) {
  std::ifstream in(GuiScript(file));
  std::stringstream text;
  text << in.rdbuf();
  std::string script = text.str();
  ReplaceAll(script, "SAVE_DIR", save_dir.string());
  return script;
}

double ColouredShare(const cv::Mat& bgr) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::Mat channels[3];
  cv::split(hsv, channels);
  const cv::Mat coloured = (channels[1] > 120) & (channels[2] > 80);
  return static_cast<double>(cv::countNonZero(coloured)) / std::max(1, bgr.cols * bgr.rows);
}

StationRun RunOffscreen(const fs::path& script, const std::string& name, const std::string& extra_args) {
  StationRun run;
  run.out_dir = MakeTempDir("gui-" + name);
  const std::string command = "DISPLAY=" + SharedXvfb().display() + " " + AnthesisBinary().string() +
                              " --offscreen --script '" + script.string() + "' --out '" + run.out_dir.string() +
                              "' " + extra_args;
  const CommandResult result = RunCommand(command, true);
  run.exit_code = result.exit_code;
  run.output = result.output;
  return run;
}

StationRun RunOffscreenText(const std::string& text, const std::string& name, const std::string& extra_args) {
  const fs::path dir = MakeTempDir("gui-script-" + name);
  const fs::path script = dir / (name + ".script");
  {
    std::ofstream out(script);
    out << text;
  }
  return RunOffscreen(script, name, extra_args);
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return nlohmann::json();
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return nlohmann::json();
  }
}

cv::Mat ReadPng(const fs::path& path) { return cv::imread(path.string(), cv::IMREAD_COLOR); }

cv::Mat Crop(const cv::Mat& image, const nlohmann::json& rect) {
  if (image.empty() || !rect.is_array() || rect.size() != 4) return cv::Mat();
  cv::Rect r(static_cast<int>(rect[0].get<double>()), static_cast<int>(rect[1].get<double>()),
             static_cast<int>(rect[2].get<double>()), static_cast<int>(rect[3].get<double>()));
  r &= cv::Rect(0, 0, image.cols, image.rows);
  if (r.area() == 0) return cv::Mat();
  return image(r).clone();
}

double Contrast(const cv::Mat& region) {
  if (region.empty()) return 0.0;
  cv::Scalar mean, stddev;
  cv::meanStdDev(region, mean, stddev);
  return (stddev[0] + stddev[1] + stddev[2]) / 3.0;
}

int LitPixels(const cv::Mat& bgr, int grey_threshold) {
  if (bgr.empty()) return 0;
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return cv::countNonZero(grey > grey_threshold);
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || a.size() != b.size() || a.type() != b.type()) return -1.0;
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  const cv::Scalar m = cv::mean(diff);
  return (m[0] + m[1] + m[2]) / 3.0;
}

int ChangedPixels(const cv::Mat& a, const cv::Mat& b, int threshold) {
  if (a.empty() || a.size() != b.size() || a.type() != b.type()) return -1;
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  cv::Mat largest = channels[0];
  for (size_t i = 1; i < channels.size(); ++i) largest = cv::max(largest, channels[i]);
  return cv::countNonZero(largest > threshold);
}

Eigen::Vector3d SimRigBoardOrigin(const robot::CameraProfile& camera, const gui::AxisPositions& at) {
  robot::sim::ChessboardSceneOptions scene;  // the station's board: 9x6, 25 mm, 20 mm margin
  auto world = robot::sim::MakeChessboardWorld(scene, 1);
  EXPECT_TRUE(world.ok() && world->chessboard);
  if (!world.ok() || !world->chessboard) return Eigen::Vector3d::Constant(std::nan(""));
  calibration::ChessboardSpec board;
  board.cols = scene.inner_cols;
  board.rows = scene.inner_rows;
  board.square_mm = scene.square_mm;
  auto target = gui::PlaceRigBoard(camera, at, board, scene.margin_mm);
  EXPECT_TRUE(target.ok());
  if (!target.ok()) return Eigen::Vector3d::Constant(std::nan(""));
  target->origin_in_world = world->chessboard->CornersInWorld().front();
  return target->OriginInMount();
}

std::string Mm(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f", value);
  return text;
}

}  // namespace anthesis::testing
