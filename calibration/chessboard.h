// Chessboard targets and their detection: OpenCV's sector-based detector
// (findChessboardCornersSB) first, the classic detector + cornerSubPix as a fallback, with a
// per-view sharpness score. Detection says nothing about whether a view is good for a solve:
// that is view_quality.h.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::calibration {

// A planar chessboard, counted in inner corners (OpenCV's pattern size).
struct ChessboardSpec {
  int cols = 9;             // inner corners along a board row (OpenCV's pattern width)
  int rows = 6;             // inner corners along a board column (pattern height)
  double square_mm = 25.0;  // edge of one square; any length unit (1.0 = "square units")

  Status Validate() const;
  int CornerCount() const { return cols * rows; }
  cv::Size PatternSize() const { return {cols, rows}; }
  // Inner-corner positions on the board plane (z = 0, square_mm units), in the row-major order
  // OpenCV's detectors return: corner (c, r) is at index r * cols + c, position (c, r) * square.
  std::vector<Eigen::Vector3d> BoardPoints() const;
  std::vector<cv::Point3f> BoardPointsCv() const;
};

// Parses "9x6" (inner corners, cols x rows) with the square size; rejects nonsense.
Expected<ChessboardSpec> ParseChessboardSpec(const std::string& size, double square_mm);

enum class ChessboardDetector { kNone, kSectorBased, kClassic };
const char* ChessboardDetectorName(ChessboardDetector detector);  // "none", "sector_based", "classic"

struct DetectionOptions {
  // Try cv::findChessboardCornersSB first (robust to blur, noise and low contrast).
  bool use_sector_based = true;
  // Fall back to cv::findChessboardCorners when SB finds nothing.
  bool classic_fallback = true;
  // Search a copy halved until it is at most this wide (640 -> 320: 4x faster), then refine
  // the corners at full resolution; 0 searches the full image only.
  int max_search_width = 400;
  // When the small copy shows no board, search the full-resolution image too (small or far
  // boards). The live preview turns this off to stay fast; files keep it on.
  bool full_resolution_retry = true;
  // cornerSubPix half-window as a fraction of the view's median corner spacing. 0.35 is the
  // most accurate on rendered boards with blur, noise and JPEG (truth known): smaller windows
  // see less of the edges, larger ones reach the neighbouring corners (OpenCV's sample uses a
  // fixed 23x23 window, which fails on boards with squares under ~25 px).
  double subpix_window_fraction = 0.35;
  // Estimate the per-view sharpness (cv::estimateChessboardSharpness).
  bool measure_sharpness = true;

  Status Validate() const;
};

struct ChessboardDetection {
  bool found = false;
  ChessboardDetector detector = ChessboardDetector::kNone;
  cv::Size image_size;               // of the image searched
  // Pixels (OpenCV convention), row-major as BoardPoints(), in the board's own order: when
  // cols + rows is odd (9x6) corner 0 is the end whose outer diagonal square is black, so
  // every view of one board numbers its corners alike; symmetric boards (8x6) start at the end
  // nearer the image's top-left. Square boards (7x7) are ambiguous: use a non-square one.
  std::vector<cv::Point2f> corners;
  // Width of the black-to-white transition (10 %..90 %) across the board's edges, pixels;
  // below ~3 is sharp, above ~5 is blurred. NaN when not measured.
  double sharpness_px = std::nan("");
  double dark_level = std::nan("");    // mean grey level of the black squares (0..255)
  double bright_level = std::nan("");  // mean grey level of the white squares (0..255)
  int subpix_half_window = 0;          // cornerSubPix half-window used, pixels
  bool found_on_small_copy = false;    // the board was found on the downscaled search image
  double detection_ms = 0.0;           // wall time of the detection
};

// The 8-bit grey image detection works on (a BGR image is converted, a grey one shared); an
// empty image or another type is an error naming `who`.
Expected<cv::Mat> GrayForDetection(const cv::Mat& image, const std::string& who);

// Finds the board in an 8-bit grey or BGR image. Not finding it is a result (found = false),
// not an error; an empty image, a wrong type or bad options are errors.
Expected<ChessboardDetection> DetectChessboard(const cv::Mat& image, const ChessboardSpec& board,
                                               const DetectionOptions& options = {});

}  // namespace anthesis::calibration
