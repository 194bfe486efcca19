#include "calibration/chessboard.h"

#include <algorithm>
#include <cstdio>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"

namespace anthesis::calibration {

Status ChessboardSpec::Validate() const {
  if (cols < 2 || rows < 2 || cols > 200 || rows > 200) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "chessboard needs 2..200 inner corners per side, got " +
                         std::to_string(cols) + "x" + std::to_string(rows));
  }
  if (!std::isfinite(square_mm) || square_mm <= 0) {
    return MakeError(ErrorCode::kInvalidArgument, "chessboard square size must be a positive number");
  }
  return Status::Ok();
}

std::vector<Eigen::Vector3d> ChessboardSpec::BoardPoints() const {
  std::vector<Eigen::Vector3d> points;
  points.reserve(static_cast<size_t>(CornerCount()));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) points.emplace_back(c * square_mm, r * square_mm, 0.0);
  }
  return points;
}

std::vector<cv::Point3f> ChessboardSpec::BoardPointsCv() const {
  std::vector<cv::Point3f> points;
  for (const Eigen::Vector3d& p : BoardPoints()) {
    points.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
  }
  return points;
}

Expected<ChessboardSpec> ParseChessboardSpec(const std::string& size, double square_mm) {
  ChessboardSpec spec;
  char x = 0;
  char extra = 0;
  if (std::sscanf(size.c_str(), "%d%c%d%c", &spec.cols, &x, &spec.rows, &extra) != 3 ||
      (x != 'x' && x != 'X')) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "board size '" + size + "' is not COLSxROWS inner corners (e.g. 9x6)");
  }
  spec.square_mm = square_mm;
  ANTHESIS_RETURN_IF_ERROR(spec.Validate());
  return spec;
}

const char* ChessboardDetectorName(ChessboardDetector detector) {
  switch (detector) {
    case ChessboardDetector::kNone: return "none";
    case ChessboardDetector::kSectorBased: return "sector_based";
    case ChessboardDetector::kClassic: return "classic";
  }
  return "none";
}

Status DetectionOptions::Validate() const {
  if (!use_sector_based && !classic_fallback) {
    return MakeError(ErrorCode::kInvalidArgument, "detection options enable no detector");
  }
  if (max_search_width < 0) return MakeError(ErrorCode::kInvalidArgument, "search width must be >= 0");
  if (!(subpix_window_fraction > 0.05 && subpix_window_fraction <= 0.5)) {
    return MakeError(ErrorCode::kInvalidArgument, "subpixel window fraction must be in (0.05, 0.5]");
  }
  return Status::Ok();
}

namespace {

// Distances between neighbouring corners along rows and columns.
std::vector<double> CornerSpacings(const std::vector<cv::Point2f>& corners, const cv::Size& pattern) {
  std::vector<double> spacings;
  for (int r = 0; r < pattern.height; ++r) {
    for (int c = 0; c < pattern.width; ++c) {
      const cv::Point2f& p = corners[static_cast<size_t>(r * pattern.width + c)];
      if (c + 1 < pattern.width) spacings.push_back(cv::norm(p - corners[static_cast<size_t>(r * pattern.width + c + 1)]));
      if (r + 1 < pattern.height) spacings.push_back(cv::norm(p - corners[static_cast<size_t>((r + 1) * pattern.width + c)]));
    }
  }
  return spacings;
}

double SmallestCornerSpacing(const std::vector<cv::Point2f>& corners, const cv::Size& pattern) {
  const std::vector<double> s = CornerSpacings(corners, pattern);
  return s.empty() ? 0.0 : *std::min_element(s.begin(), s.end());
}

double MedianCornerSpacing(const std::vector<cv::Point2f>& corners, const cv::Size& pattern) {
  std::vector<double> s = CornerSpacings(corners, pattern);
  if (s.empty()) return 0.0;
  std::nth_element(s.begin(), s.begin() + static_cast<long>(s.size() / 2), s.end());
  return s[s.size() / 2];
}

// Finds the pattern in one image with SB, then the classic detector.
ChessboardDetector FindPattern(const cv::Mat& gray, const cv::Size& pattern, const DetectionOptions& options,
                               std::vector<cv::Point2f>* corners) {
  // No CALIB_CB_NORMALIZE_IMAGE for SB: its histogram equalisation loses most boards in dark
  // images (5 of 28 real views found with it, 28 of 28 without).
  if (options.use_sector_based && cv::findChessboardCornersSB(gray, pattern, *corners, 0)) {
    return ChessboardDetector::kSectorBased;
  }
  corners->clear();
  if (options.classic_fallback &&
      cv::findChessboardCorners(gray, pattern, *corners,
                                cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
    return ChessboardDetector::kClassic;
  }
  corners->clear();
  return ChessboardDetector::kNone;
}

bool AllInside(const std::vector<cv::Point2f>& corners, const cv::Size& size) {
  for (const cv::Point2f& p : corners) {
    if (!(p.x >= -0.5f && p.y >= -0.5f && p.x <= size.width - 0.5f && p.y <= size.height - 0.5f)) {
      return false;
    }
  }
  return true;
}

// Mean grey level in a small disc-ish window, or -1 when the window leaves the image.
double MeanGrey(const cv::Mat& gray, const cv::Point2f& centre, double radius) {
  const int r = std::max(1, static_cast<int>(radius));
  const int x = static_cast<int>(std::lround(centre.x));
  const int y = static_cast<int>(std::lround(centre.y));
  if (x - r < 0 || y - r < 0 || x + r >= gray.cols || y + r >= gray.rows) return -1.0;
  return cv::mean(gray(cv::Rect(x - r, y - r, 2 * r + 1, 2 * r + 1)))[0];
}

// Puts the corners in the board's own order, so that every view of one physical board (and
// both cameras of a stereo pair) numbers its corners the same way. A board whose cols + rows
// is odd tells its two ends apart by colour: corner 0 is the end whose outer diagonal square
// is dark. A symmetric board cannot: corner 0 is then the end nearer the image's top-left.
void PutInBoardOrder(const cv::Mat& gray, const cv::Size& pattern, std::vector<cv::Point2f>* corners) {
  const int w = pattern.width;
  const int h = pattern.height;
  auto at = [&](int c, int r) { return (*corners)[static_cast<size_t>(r * w + c)]; };
  const cv::Point2f first = at(0, 0);
  const cv::Point2f last = at(w - 1, h - 1);
  bool reverse = (last.x - first.x) + (last.y - first.y) < 0;
  if ((w + h) % 2 == 1) {
    const cv::Point2f first_square = first + 0.5f * (first - at(1, 0)) + 0.5f * (first - at(0, 1));
    const cv::Point2f last_square = last + 0.5f * (last - at(w - 2, h - 1)) + 0.5f * (last - at(w - 1, h - 2));
    const double radius = 0.2 * SmallestCornerSpacing(*corners, pattern);
    const double first_grey = MeanGrey(gray, first_square, radius);
    const double last_grey = MeanGrey(gray, last_square, radius);
    if (first_grey >= 0 && last_grey >= 0) {
      reverse = first_grey > last_grey;
    } else if (first_grey >= 0 || last_grey >= 0) {
      // One end square is outside the image: compare the visible one with the board's middle.
      const double mid = cv::mean(gray(cv::boundingRect(*corners) & cv::Rect(0, 0, gray.cols, gray.rows)))[0];
      reverse = first_grey >= 0 ? first_grey > mid : last_grey < mid;
    }
  }
  if (reverse) std::reverse(corners->begin(), corners->end());
}

}  // namespace

Expected<cv::Mat> GrayForDetection(const cv::Mat& image, const std::string& who) {
  if (image.empty()) return MakeError(ErrorCode::kInvalidArgument, who + " got an empty image");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return MakeError(ErrorCode::kUnsupported,
                     who + " needs an 8-bit grey or BGR image, got type " + cv::typeToString(image.type()));
  }
  if (image.channels() == 1) return image;
  cv::Mat gray;
  try {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, who + ": " + e.what());
  }
  return gray;
}

Expected<ChessboardDetection> DetectChessboard(const cv::Mat& image, const ChessboardSpec& board,
                                               const DetectionOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  const Stopwatch timer;
  auto gray_or = GrayForDetection(image, "chessboard detection");
  if (!gray_or.ok()) return gray_or.error();
  const cv::Mat gray = std::move(gray_or).value();
  ChessboardDetection result;
  result.image_size = image.size();
  try {
    const cv::Size pattern = board.PatternSize();
    std::vector<cv::Point2f> corners;
    // Search a downscaled copy first; corners scale back with the pixel-centre convention
    // (full = scale * small + (scale - 1) / 2) and are refined at full resolution below.
    int scale = 1;
    while (options.max_search_width > 0 && gray.cols / scale > options.max_search_width) scale *= 2;
    if (scale > 1) {
      cv::Mat small;
      cv::resize(gray, small, cv::Size(gray.cols / scale, gray.rows / scale), 0, 0, cv::INTER_AREA);
      result.detector = FindPattern(small, pattern, options, &corners);
      if (result.detector != ChessboardDetector::kNone) {
        result.found_on_small_copy = true;
        for (cv::Point2f& p : corners) p = p * static_cast<float>(scale) + cv::Point2f(0.5f, 0.5f) * static_cast<float>(scale - 1);
      }
    }
    if (result.detector == ChessboardDetector::kNone && (scale == 1 || options.full_resolution_retry)) {
      result.detector = FindPattern(gray, pattern, options, &corners);
    }
    if (result.detector != ChessboardDetector::kNone && static_cast<int>(corners.size()) == board.CornerCount()) {
      // SB's own corners are only good to ~0.2 px; cornerSubPix with a window scaled to the
      // squares brings them to ~0.05 px on rendered boards.
      const double spacing = MedianCornerSpacing(corners, pattern);
      const int half = std::max(2, static_cast<int>(std::lround(options.subpix_window_fraction * spacing)));
      result.subpix_half_window = half;
      const std::vector<cv::Point2f> coarse = corners;
      cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
      // A refinement that wanders off (a specular spot, a finger on the board) keeps the
      // detector's position instead.
      const double max_move = std::max(2.0 * scale, 0.25 * spacing);
      for (size_t i = 0; i < corners.size(); ++i) {
        if (!(cv::norm(corners[i] - coarse[i]) <= max_move)) corners[i] = coarse[i];
      }
    }
    if (result.detector != ChessboardDetector::kNone &&
        static_cast<int>(corners.size()) == board.CornerCount() && AllInside(corners, image.size())) {
      result.found = true;
      PutInBoardOrder(gray, pattern, &corners);
      result.corners = std::move(corners);
      if (options.measure_sharpness) {
        const cv::Scalar s = cv::estimateChessboardSharpness(gray, pattern, result.corners);
        result.sharpness_px = s[0];
        result.dark_level = s[1];
        result.bright_level = s[2];
      }
    } else {
      result.detector = ChessboardDetector::kNone;
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("OpenCV chessboard detection failed: ") + e.what());
  }
  result.detection_ms = timer.ElapsedMs();
  return result;
}

}  // namespace anthesis::calibration
