// Draws what the detector found onto a colour image: a tint over the flower mask, petal
// contours, fitted ellipses, pistil points, orientation arrows, stamen centroids, ids and
// scores, each switchable. The CLI writes it as a PNG; the station GUI shows the same picture.
#pragma once

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/detector.h"

namespace anthesis::vision {

struct OverlayOptions {
  bool mask_tint = true;           // tint flower pixels
  double tint_alpha = 0.35;        // tint opacity in [0, 1]
  cv::Scalar tint_bgr{255, 0, 255};        // tint colour (magenta: visible on yellow, white, green)
  bool stamen_tint = true;         // tint stamen pixels (chrysanthemum) in their own colour
  bool contours = true;            // petal contours (cyan)
  bool ellipses = true;            // AMS ellipses and their axes (green)
  bool pistils = true;             // pistil points A (red dot) and centres B (green cross)
  bool arrows = true;              // growth orientation A -> B (orange), drawn at least a
                                   // semi-major axis long so short arrows stay visible
  bool stamen_centroids = true;    // stamen centroids (blue ring)
  bool labels = true;              // "#id score" beside each flower
  int thickness_px = 1;            // line thickness, 1..10
  double font_scale = 0.4;         // label font scale, (0, 4]

  Status Validate() const;
};

// Draws in place on canvas_bgr (CV_8UC3, the size of the detected image).
Status DrawDetections(cv::Mat& canvas_bgr, const DetectionResult& result, const OverlayOptions& options);

// A copy of image_bgr with the detections drawn on it.
Expected<cv::Mat> RenderOverlay(const cv::Mat& image_bgr, const DetectionResult& result,
                                const OverlayOptions& options = OverlayOptions());

}  // namespace anthesis::vision
