// Helpers shared by the headless subcommands: one-line errors with exit codes, image and JSON
// file I/O with checks, and a terminal progress bar.
#pragma once

#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::cli {

// Exit codes of the `anthesis` binary.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;     // the work failed (a solve, a device)
inline constexpr int kExitBadInput = 2;    // missing/corrupt/wrong input or arguments

// Prints "anthesis <command>: error: <message>" on stderr and ends the command with the exit
// code (kExitBadInput for input errors, kExitFailure otherwise) by throwing CLI::RuntimeError.
[[noreturn]] void Fail(const std::string& command, const Error& error);

// Unwraps an Expected or fails the command with its error.
template <typename T>
T OrFail(const std::string& command, Expected<T> value) {
  if (!value.ok()) Fail(command, value.error());
  return std::move(value).value();
}
inline void OrFail(const std::string& command, const Status& status) {
  if (!status.ok()) Fail(command, status.error());
}

// Reads an image file as 8-bit BGR (colour) or 8-bit grey: clear errors for a missing file, a
// directory, an unreadable or corrupt file, and an empty image.
enum class ImageRead { kColor, kGray, kUnchanged };
Expected<cv::Mat> ReadImage(const std::filesystem::path& path, ImageRead mode = ImageRead::kColor);
Status WriteImage(const std::filesystem::path& path, const cv::Mat& image);

Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& json);
Expected<nlohmann::json> ReadJsonFile(const std::filesystem::path& path);
Status EnsureDirectory(const std::filesystem::path& path);

// A one-line progress bar on stderr (only when stderr is a terminal, so logs stay clean).
class ProgressBar {
 public:
  explicit ProgressBar(std::string label);
  ~ProgressBar();
  void Update(double fraction, const std::string& stage = "");
  void Finish();

 private:
  std::string label_;
  bool tty_ = false;
  bool finished_ = false;
  int last_percent_ = -1;
};

}  // namespace anthesis::cli
