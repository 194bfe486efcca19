// Is a detected view good for a solve? Blur, contrast, obliqueness, size and closeness to the
// image border, each with a one-line reason when the view should be left out.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/chessboard.h"

namespace anthesis::calibration {

enum class ViewIssue {
  kTooBlurred,    // wide edges: focus or motion blur biases the corners
  kLowContrast,   // black and white squares too close in grey level
  kTooOblique,    // board seen nearly edge-on: corners smear along the view direction
  kTooSmall,      // squares too few pixels wide to locate corners
  kAtImageBorder  // board partly out of frame: corners too close to the edge to refine
};
const char* ViewIssueName(ViewIssue issue);  // "too_blurred", "low_contrast", ...

struct ViewProblem {
  ViewIssue issue = ViewIssue::kTooBlurred;
  std::string message;  // one line with the measured value and the limit
};

struct ViewQualityOptions {
  double max_edge_width_px = 5.0;  // sharpness (10-90 % edge width) above this: too blurred
  double min_contrast = 30.0;      // bright - dark grey levels below this: low contrast
  double max_tilt_deg = 70.0;      // board normal vs line of sight above this: too oblique
  double min_square_px = 6.0;      // median corner spacing below this: too small
  // Corners must be at least this many corner spacings inside the image (the subpixel
  // window and the outer squares need the room).
  double min_border_clearance_squares = 0.5;
  // Focal length (pixels) for the tilt estimate before any calibration; 0 = image width
  // (~53 degrees across). A known camera is used instead when given.
  double focal_guess_px = 0.0;

  Status Validate() const;
};

struct ViewQuality {
  double sharpness_px = std::nan("");  // edge width, from the detection
  double contrast = std::nan("");      // bright - dark grey levels
  double tilt_deg = 0.0;               // board normal vs line of sight to the board centre
  double tilt_x_deg = 0.0;             // about the image x axis; > 0: top edge farther away
  double tilt_y_deg = 0.0;             // about the image y axis; > 0: right edge farther away
  double distance = 0.0;               // board centre distance, board units (rough before calibration)
  double square_px = 0.0;              // median corner spacing in pixels
  double border_clearance_px = 0.0;    // closest corner to the image border
  std::vector<ViewProblem> problems;   // empty when the view is usable

  bool usable() const { return problems.empty(); }
  std::string Summary() const;  // "usable" or the problems joined with "; "
};

// Measures a found detection. `camera`, when given (a previous calibration), makes the tilt
// and distance exact; otherwise they come from a pinhole guess.
Expected<ViewQuality> AssessView(const ChessboardDetection& detection, const ChessboardSpec& board,
                                 const ViewQualityOptions& options = {}, const CameraModel* camera = nullptr);

}  // namespace anthesis::calibration
