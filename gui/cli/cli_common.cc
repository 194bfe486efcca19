#include "gui/cli/cli_common.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

namespace anthesis::cli {

namespace fs = std::filesystem;

void Fail(const std::string& command, const Error& error) {
  std::cerr << "anthesis " << command << ": error: " << error.message << std::endl;
  const bool input_error = error.code == ErrorCode::kInvalidArgument ||
                           error.code == ErrorCode::kNotFound ||
                           error.code == ErrorCode::kParseError ||
                           error.code == ErrorCode::kUnsupported;
  throw CLI::RuntimeError(input_error ? kExitBadInput : kExitFailure);
}

Expected<cv::Mat> ReadImage(const fs::path& path, ImageRead mode) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return MakeError(ErrorCode::kNotFound, "image '" + path.string() + "' does not exist");
  }
  if (fs::is_directory(path, ec)) {
    return MakeError(ErrorCode::kInvalidArgument, "'" + path.string() + "' is a directory, not an image");
  }
  if (fs::file_size(path, ec) == 0) {
    return MakeError(ErrorCode::kInvalidArgument, "image '" + path.string() + "' is an empty file");
  }
  int flags = cv::IMREAD_COLOR;
  if (mode == ImageRead::kGray) flags = cv::IMREAD_GRAYSCALE;
  if (mode == ImageRead::kUnchanged) flags = cv::IMREAD_UNCHANGED;
  cv::Mat image;
  try {
    image = cv::imread(path.string(), flags);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kParseError, "cannot decode image '" + path.string() + "': " + e.what());
  }
  if (image.empty()) {
    return MakeError(ErrorCode::kParseError, "cannot decode image '" + path.string() +
                                                 "' (not an image, or a corrupt or unsupported file)");
  }
  return image;
}

Status WriteImage(const fs::path& path, const cv::Mat& image) {
  if (image.empty()) return MakeError(ErrorCode::kInvalidArgument, "refusing to write an empty image");
  if (path.has_parent_path()) {
    ANTHESIS_RETURN_IF_ERROR(EnsureDirectory(path.parent_path()));
  }
  try {
    if (!cv::imwrite(path.string(), image)) {
      return MakeError(ErrorCode::kIoError, "cannot write image '" + path.string() + "'");
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kIoError, "cannot write image '" + path.string() + "': " + e.what());
  }
  return Status::Ok();
}

Status WriteJsonFile(const fs::path& path, const nlohmann::json& json) {
  if (path.has_parent_path()) {
    ANTHESIS_RETURN_IF_ERROR(EnsureDirectory(path.parent_path()));
  }
  // Write to a temporary file and rename, so a crash never leaves a half-written report.
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) return MakeError(ErrorCode::kIoError, "cannot open '" + path.string() + "' for writing");
    out << json.dump(2) << '\n';
    if (!out) return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "': " + ec.message());
  return Status::Ok();
}

Expected<nlohmann::json> ReadJsonFile(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return MakeError(ErrorCode::kNotFound, "cannot open '" + path.string() + "'");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return MakeError(ErrorCode::kParseError, "'" + path.string() + "' is not valid JSON: " + e.what());
  }
}

Status EnsureDirectory(const fs::path& path) {
  if (path.empty()) return Status::Ok();
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec || !fs::is_directory(path, ec)) {
    return MakeError(ErrorCode::kIoError, "cannot create directory '" + path.string() + "'");
  }
  return Status::Ok();
}

ProgressBar::ProgressBar(std::string label) : label_(std::move(label)), tty_(isatty(STDERR_FILENO) != 0) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Update(double fraction, const std::string& stage) {
  if (!tty_ || finished_) return;
  const int percent = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * 100.0);
  if (percent == last_percent_) return;
  last_percent_ = percent;
  constexpr int kWidth = 30;
  const int filled = percent * kWidth / 100;
  std::fprintf(stderr, "\r%s [%.*s%*s] %3d%% %-30.30s", label_.c_str(), filled,
               "##############################", kWidth - filled, "", percent, stage.c_str());
  std::fflush(stderr);
}

void ProgressBar::Finish() {
  if (!tty_ || finished_) return;
  finished_ = true;
  if (last_percent_ >= 0) std::fprintf(stderr, "\n");
}

}  // namespace anthesis::cli
