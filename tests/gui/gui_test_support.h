// Support for the off-screen GUI tests: each test process starts its own Xvfb (on a free
// display number chosen by Xvfb itself, -displayfd) and runs `anthesis --offscreen` on it.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "gui/app/rig_geometry.h"
#include "robot/rig_profile.h"
#include "tests/support/test_data.h"

namespace anthesis::testing {

class XvfbDisplay {
 public:
  // Starts Xvfb; empty display() and a reason in error() when it could not.
  XvfbDisplay();
  ~XvfbDisplay();
  XvfbDisplay(const XvfbDisplay&) = delete;
  XvfbDisplay& operator=(const XvfbDisplay&) = delete;

  const std::string& display() const { return display_; }  // ":N"
  const std::string& error() const { return error_; }

 private:
  pid_t pid_ = -1;
  std::string display_;
  std::string error_;
};

// The process's Xvfb, started on first use and stopped at exit.
const XvfbDisplay& SharedXvfb();

// Skips the test when no X server could be started.
#define ANTHESIS_REQUIRE_XVFB()                                                         \
  if (::anthesis::testing::SharedXvfb().display().empty())                              \
  GTEST_SKIP() << "Xvfb could not start: " << ::anthesis::testing::SharedXvfb().error()

struct StationRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
  std::filesystem::path out_dir;
};

// Runs `anthesis --offscreen --script SCRIPT --out OUT EXTRA` on the shared Xvfb.
StationRun RunOffscreen(const std::filesystem::path& script, const std::string& name,
                        const std::string& extra_args = "");
// Writes `text` as a script into a fresh folder and runs it.
StationRun RunOffscreenText(const std::string& text, const std::string& name,
                            const std::string& extra_args = "");

std::filesystem::path GuiScript(const std::string& file);  // tests/gui/scripts/<file>
// Replaces every `from` in `text` by `to` (left to right, not inside what was put in);
// returns how many there were.
int ReplaceAll(std::string& text, const std::string& from, const std::string& to);
// The text of tests/gui/scripts/<file> with every SAVE_DIR replaced by `save_dir`.
std::string GuiScriptWithSaveDir(const std::string& file, const std::filesystem::path& save_dir);
nlohmann::json ReadJson(const std::filesystem::path& path);
cv::Mat ReadPng(const std::filesystem::path& path);

// The screenshot region named by a [x, y, w, h] rect from the dump's "ui" (clipped).
cv::Mat Crop(const cv::Mat& image, const nlohmann::json& rect);
// Mean per-channel standard deviation of a region: 0 for a flat fill.
double Contrast(const cv::Mat& region);
// Pixels of a BGR region whose grey level exceeds `grey_threshold` (not black).
int LitPixels(const cv::Mat& bgr, int grey_threshold);
// Share of strongly coloured pixels (drawChessboardCorners' rainbow) in a BGR region.
double ColouredShare(const cv::Mat& bgr);
// Mean absolute difference between two regions of the same size.
double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b);
// Pixels whose largest channel difference exceeds `threshold` (-1 for different sizes).
int ChangedPixels(const cv::Mat& a, const cv::Mat& b, int threshold);

// Where the station's simulated "rigboard" source puts the 9x6, 25 mm board's first inner
// corner when `camera`'s source opens with the gantry at `at`: the sim's truth, computed here
// with the same placement (gantry coordinates for a fixed board, carriage coordinates for a
// board on the carriage).
Eigen::Vector3d SimRigBoardOrigin(const robot::CameraProfile& camera, const gui::AxisPositions& at);

// A script number with 3 decimals ("-123.456").
std::string Mm(double value);

}  // namespace anthesis::testing
