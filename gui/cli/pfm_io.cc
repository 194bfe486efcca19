#include "gui/cli/pfm_io.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gui/cli/cli_common.h"

namespace anthesis::cli {

namespace fs = std::filesystem;

namespace {

// Reads one whitespace-separated header token; false at end of file.
bool ReadToken(std::istream& in, std::string& token) {
  token.clear();
  int c = in.get();
  while (c != EOF && std::isspace(c)) c = in.get();
  while (c != EOF && !std::isspace(c)) {
    token.push_back(static_cast<char>(c));
    if (token.size() > 32) return false;
    c = in.get();
  }
  // The single whitespace character after the last token (consumed above) ends the header.
  return !token.empty();
}

uint32_t ByteSwap(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xFF00u) | ((v << 8) & 0xFF0000u) | (v << 24);
}

}  // namespace

Expected<cv::Mat> ReadPfm(const fs::path& path) {
  const std::string name = "'" + path.string() + "'";
  std::error_code ec;
  if (!fs::exists(path, ec)) return MakeError(ErrorCode::kNotFound, "PFM file " + name + " does not exist");
  if (fs::is_directory(path, ec)) return MakeError(ErrorCode::kInvalidArgument, name + " is a directory, not a PFM file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kIoError, "cannot open " + name);
  std::string magic;
  std::string w_token;
  std::string h_token;
  std::string scale_token;
  if (!ReadToken(in, magic) || (magic != "Pf" && magic != "PF")) {
    return MakeError(ErrorCode::kParseError, name + " is not a PFM file (no 'Pf' or 'PF' header)");
  }
  if (!ReadToken(in, w_token) || !ReadToken(in, h_token) || !ReadToken(in, scale_token)) {
    return MakeError(ErrorCode::kParseError, name + " has a truncated PFM header");
  }
  int width = 0;
  int height = 0;
  double scale = 0.0;
  try {
    size_t used = 0;
    width = std::stoi(w_token, &used);
    if (used != w_token.size()) throw std::invalid_argument("width");
    height = std::stoi(h_token, &used);
    if (used != h_token.size()) throw std::invalid_argument("height");
    scale = std::stod(scale_token, &used);
    if (used != scale_token.size()) throw std::invalid_argument("scale");
  } catch (const std::exception&) {
    return MakeError(ErrorCode::kParseError, name + " has a malformed PFM header ('" + w_token + " " + h_token +
                                                 " " + scale_token + "')");
  }
  if (width <= 0 || height <= 0 || width > 100000 || height > 100000 || scale == 0.0 || !std::isfinite(scale)) {
    return MakeError(ErrorCode::kParseError, name + " has an invalid PFM size or scale (" + w_token + "x" +
                                                 h_token + ", scale " + scale_token + ")");
  }
  const int channels = magic == "PF" ? 3 : 1;
  cv::Mat image(height, width, CV_MAKETYPE(CV_32F, channels));
  const size_t row_bytes = static_cast<size_t>(width) * channels * sizeof(float);
  const bool file_little = scale < 0.0;
  const bool swap = file_little != (std::endian::native == std::endian::little);
  for (int row = height - 1; row >= 0; --row) {  // stored bottom row first
    auto* dst = image.ptr<uint8_t>(row);
    in.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(row_bytes));
    if (static_cast<size_t>(in.gcount()) != row_bytes) {
      return MakeError(ErrorCode::kParseError, name + " is truncated: expected " + std::to_string(height) +
                                                   " rows of " + std::to_string(width) + " values");
    }
    if (swap) {
      auto* words = reinterpret_cast<uint32_t*>(dst);
      for (size_t i = 0; i < row_bytes / 4; ++i) words[i] = ByteSwap(words[i]);
    }
  }
  return image;
}

Status WritePfm(const fs::path& path, const cv::Mat& image) {
  if (image.empty() || (image.type() != CV_32FC1 && image.type() != CV_32FC3)) {
    return MakeError(ErrorCode::kInvalidArgument, "PFM output must be a non-empty CV_32FC1 or CV_32FC3 image");
  }
  if (path.has_parent_path()) ANTHESIS_RETURN_IF_ERROR(EnsureDirectory(path.parent_path()));
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) return MakeError(ErrorCode::kIoError, "cannot open '" + path.string() + "' for writing");
    const bool little = std::endian::native == std::endian::little;
    out << (image.channels() == 3 ? "PF" : "Pf") << '\n'
        << image.cols << ' ' << image.rows << '\n'
        << (little ? "-1" : "1") << '\n';
    const size_t row_bytes = static_cast<size_t>(image.cols) * image.channels() * sizeof(float);
    for (int row = image.rows - 1; row >= 0; --row) {
      out.write(reinterpret_cast<const char*>(image.ptr<uint8_t>(row)), static_cast<std::streamsize>(row_bytes));
    }
    if (!out) return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "': " + ec.message());
  return Status::Ok();
}

}  // namespace anthesis::cli
