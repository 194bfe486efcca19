#include "vision/overlay.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

const cv::Scalar kContour(255, 255, 0);
const cv::Scalar kEllipse(0, 220, 0);
const cv::Scalar kPistil(0, 0, 255);
const cv::Scalar kArrow(0, 140, 255);
const cv::Scalar kStamen(255, 80, 0);
const cv::Scalar kStamenTint(0, 200, 255);
const cv::Scalar kLabel(255, 255, 255);

constexpr double kPi = 3.14159265358979323846;

void Tint(cv::Mat& canvas, const cv::Mat& mask, const cv::Scalar& colour, double alpha) {
  if (mask.empty() || mask.size() != canvas.size()) return;
  cv::Mat coloured(canvas.size(), CV_8UC3, colour);
  cv::Mat blended;
  cv::addWeighted(canvas, 1.0 - alpha, coloured, alpha, 0.0, blended);
  blended.copyTo(canvas, mask);
}

cv::Point Px(const cv::Point2d& p) { return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))}; }

}  // namespace

Status OverlayOptions::Validate() const {
  if (!(tint_alpha >= 0.0 && tint_alpha <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "overlay tint_alpha must be in [0, 1]");
  }
  if (thickness_px < 1 || thickness_px > 10) {
    return MakeError(ErrorCode::kInvalidArgument, "overlay thickness_px must be in [1, 10]");
  }
  if (!(font_scale > 0.0 && font_scale <= 4.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "overlay font_scale must be in (0, 4]");
  }
  return Status::Ok();
}

Status DrawDetections(cv::Mat& canvas, const DetectionResult& result, const OverlayOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(canvas, CV_8UC3, "overlay canvas"));
  if (!result.mask.empty()) {
    ANTHESIS_RETURN_IF_ERROR(CheckSameSize(canvas, result.mask, "overlay canvas and detection mask"));
  }
  try {
    const int t = options.thickness_px;
    if (options.mask_tint) Tint(canvas, result.mask, options.tint_bgr, options.tint_alpha);
    if (options.stamen_tint) Tint(canvas, result.stamen_mask, kStamenTint, options.tint_alpha);
    for (const auto& f : result.flowers) {
      if (options.contours && !f.contour.empty()) {
        cv::polylines(canvas, std::vector<std::vector<cv::Point>>{f.contour}, true, kContour, t, cv::LINE_AA);
      }
      const cv::Point2d b = f.ellipse.centre;
      if (options.ellipses) {
        const cv::RotatedRect box(cv::Point2f(static_cast<float>(b.x), static_cast<float>(b.y)),
                                  cv::Size2f(static_cast<float>(2 * f.ellipse.semi_major_px),
                                             static_cast<float>(2 * f.ellipse.semi_minor_px)),
                                  static_cast<float>(f.ellipse.angle_deg));
        cv::ellipse(canvas, box, kEllipse, t, cv::LINE_AA);
        const double th = f.ellipse.angle_deg * kPi / 180.0;
        const cv::Point2d major(std::cos(th) * f.ellipse.semi_major_px, std::sin(th) * f.ellipse.semi_major_px);
        const cv::Point2d minor(-std::sin(th) * f.ellipse.semi_minor_px, std::cos(th) * f.ellipse.semi_minor_px);
        cv::line(canvas, Px(b - major), Px(b + major), kEllipse, 1, cv::LINE_AA);
        cv::line(canvas, Px(b - minor), Px(b + minor), kEllipse, 1, cv::LINE_AA);
      }
      if (options.arrows && f.pistil_found && std::isfinite(f.orientation_deg)) {
        const double th = f.orientation_deg * kPi / 180.0;
        const double length = std::max(cv::norm(f.centre - f.pistil), f.ellipse.semi_major_px);
        const cv::Point2d tip = f.pistil + cv::Point2d(std::cos(th), std::sin(th)) * length;
        cv::arrowedLine(canvas, Px(f.pistil), Px(tip), kArrow, t + 1, cv::LINE_AA, 0, 0.2);
      }
      if (options.pistils) {
        cv::drawMarker(canvas, Px(f.centre), kEllipse, cv::MARKER_CROSS, 8, t, cv::LINE_AA);
        if (f.pistil_found) cv::circle(canvas, Px(f.pistil), 3, kPistil, cv::FILLED, cv::LINE_AA);
      }
      if (options.stamen_centroids && f.stamen_centroid) {
        cv::circle(canvas, Px(*f.stamen_centroid), 5, kStamen, t, cv::LINE_AA);
      }
      if (options.labels) {
        char text[48];
        std::snprintf(text, sizeof(text), "#%d %.2f", f.id, f.score);
        const cv::Point at(f.bbox.x, std::max(10, f.bbox.y - 3));
        cv::putText(canvas, text, at, cv::FONT_HERSHEY_SIMPLEX, options.font_scale, cv::Scalar(0, 0, 0), t + 2, cv::LINE_AA);
        cv::putText(canvas, text, at, cv::FONT_HERSHEY_SIMPLEX, options.font_scale, kLabel, t, cv::LINE_AA);
      }
    }
    return Status::Ok();
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("overlay drawing failed: ") + e.what());
  }
}

Expected<cv::Mat> RenderOverlay(const cv::Mat& image_bgr, const DetectionResult& result,
                                const OverlayOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image_bgr, CV_8UC3, "image"));
  cv::Mat canvas = image_bgr.clone();
  ANTHESIS_RETURN_IF_ERROR(DrawDetections(canvas, result, options));
  return canvas;
}

}  // namespace anthesis::vision
