#include "vision/keypoints.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;

double Circularity(const std::vector<cv::Point>& contour, double area) {
  const double perimeter = cv::arcLength(contour, true);
  if (perimeter <= 0.0) return 0.0;
  return std::min(1.0, 4.0 * kPi * area / (perimeter * perimeter));
}

}  // namespace

Status PistilOptions::Validate() const {
  const bool ok = std::isfinite(blur_sigma_px) && blur_sigma_px >= 0.0 && blur_sigma_px <= 20.0 &&
                  std::isfinite(window_fraction) && window_fraction > 0.0 && window_fraction <= 5.0 &&
                  std::isfinite(darker_by) && darker_by >= 0.0 && darker_by <= 255.0 &&
                  boundary_px >= 0 && boundary_px <= 50 && open_radius_px >= 0 &&
                  open_radius_px <= 20 && min_area_px >= 1 && std::isfinite(max_area_fraction) &&
                  max_area_fraction > 0.0 && max_area_fraction <= 1.0 &&
                  std::isfinite(max_offset_fraction) && max_offset_fraction > 0.0;
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "pistil options out of range (blur sigma 0..20 px, window fraction 0..5, "
                     "darker_by 0..255, boundary 0..50 px, open radius 0..20 px, min area >= 1, "
                     "max area fraction 0..1, max offset fraction > 0; no NaN)");
  }
  return Status::Ok();
}

Expected<PistilResult> FindPistil(const cv::Mat& image_bgr, const cv::Mat& region_mask,
                                  const cv::Rect& roi, const PistilOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(image_bgr, CV_8UC3, "colour image"));
  ANTHESIS_RETURN_IF_ERROR(CheckImage(region_mask, CV_8UC1, "flower mask"));
  if ((roi & cv::Rect(0, 0, image_bgr.cols, image_bgr.rows)) != roi || roi.size() != region_mask.size()) {
    return MakeError(ErrorCode::kInvalidArgument, "flower ROI is outside the image or does not match its mask");
  }
  try {
    PistilResult result;
    const double area = cv::countNonZero(region_mask);
    if (area < 4 * options.min_area_px) return result;  // too small to hold a pistil
    const double radius = std::sqrt(area / kPi);
    // Grey ROI, blurred (paper C: greyscale, Gaussian blur).
    cv::Mat grey;
    cv::cvtColor(image_bgr(roi), grey, cv::COLOR_BGR2GRAY);
    cv::Mat grey_f;
    grey.convertTo(grey_f, CV_32F);
    if (options.blur_sigma_px > 0.0) cv::GaussianBlur(grey_f, grey_f, cv::Size(), options.blur_sigma_px);
    // Adaptive threshold inside the flower mask: compare each pixel with the mean of the
    // *flower* pixels in a window around it (normalised box filter, cost independent of the
    // window), so the dark background outside the petals does not pull the local mean down.
    cv::Mat inside;
    region_mask.convertTo(inside, CV_32F, 1.0 / 255.0);
    const int half = std::max(2, static_cast<int>(std::lround(options.window_fraction * radius)));
    const cv::Size window(2 * half + 1, 2 * half + 1);
    cv::Mat weighted_sum;
    cv::Mat weight;
    cv::boxFilter(grey_f.mul(inside), weighted_sum, CV_32F, window, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    cv::boxFilter(inside, weight, CV_32F, window, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    cv::Mat local_mean = weighted_sum / cv::max(weight, 1e-6);
    cv::Mat darker = grey_f < (local_mean - options.darker_by);
    cv::Mat interior = region_mask.clone();
    if (options.boundary_px > 0) {
      cv::erode(region_mask, interior,
                cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                          cv::Size(2 * options.boundary_px + 1, 2 * options.boundary_px + 1)),
                cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    }
    cv::Mat pistil = darker & interior;
    // Erode/dilate (paper C) to drop thin dark lines between petals and single noisy pixels.
    if (options.open_radius_px > 0) {
      const int r = options.open_radius_px;
      cv::morphologyEx(pistil, pistil, cv::MORPH_OPEN,
                       cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(pistil, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    const cv::Moments region_moments = cv::moments(region_mask, true);
    const cv::Point2d region_centre(region_moments.m10 / region_moments.m00,
                                    region_moments.m01 / region_moments.m00);
    double best = -1.0;
    for (auto& contour : contours) {
      const cv::Moments m = cv::moments(contour);
      // Small contours: contourArea underestimates; count their pixels' bounding area instead.
      const double contour_area = std::max(m.m00, static_cast<double>(contour.size()));
      if (contour_area < options.min_area_px || contour_area > options.max_area_fraction * area) continue;
      const cv::Point2d centre = m.m00 > 0.0 ? cv::Point2d(m.m10 / m.m00, m.m01 / m.m00)
                                             : cv::Point2d(cv::mean(contour)[0], cv::mean(contour)[1]);
      if (cv::norm(centre - region_centre) > options.max_offset_fraction * radius) continue;
      const double circularity = contour.size() < 5 ? 0.5 : Circularity(contour, m.m00);
      if (circularity > best) {
        best = circularity;
        result.found = true;
        result.point = centre + cv::Point2d(roi.x, roi.y);
        result.circularity = circularity;
        result.area_px = contour_area;
        result.contour = contour;
      }
    }
    for (auto& p : result.contour) p += roi.tl();
    return result;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("pistil search failed: ") + e.what());
  }
}

Expected<EllipseFit> FitPetalEllipse(const std::vector<cv::Point>& contour, EllipsePoints points) {
  std::vector<cv::Point> pts = contour;
  if (points == EllipsePoints::kConvexHull && contour.size() >= 3) cv::convexHull(contour, pts);
  if (pts.size() < 5) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "an ellipse needs at least 5 contour points, got " + std::to_string(pts.size()));
  }
  try {
    const cv::RotatedRect box = cv::fitEllipseAMS(pts);
    if (!std::isfinite(box.center.x) || !std::isfinite(box.center.y) || !(box.size.width > 0.0f) ||
        !(box.size.height > 0.0f)) {
      return MakeError(ErrorCode::kInvalidArgument, "the contour does not determine an ellipse");
    }
    EllipseFit fit;
    fit.centre = box.center;
    double angle = box.angle;
    if (box.size.width >= box.size.height) {
      fit.semi_major_px = box.size.width / 2.0;
      fit.semi_minor_px = box.size.height / 2.0;
    } else {
      fit.semi_major_px = box.size.height / 2.0;
      fit.semi_minor_px = box.size.width / 2.0;
      angle += 90.0;
    }
    fit.angle_deg = std::fmod(std::fmod(angle, 180.0) + 180.0, 180.0);
    return fit;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("ellipse fit failed: ") + e.what());
  }
}

double OrientationDeg(const cv::Point2d& a, const cv::Point2d& b) {
  const cv::Point2d d = b - a;
  if (d.x == 0.0 && d.y == 0.0) return std::numeric_limits<double>::quiet_NaN();
  const double deg = std::atan2(d.y, d.x) * 180.0 / kPi;
  return deg < 0.0 ? deg + 360.0 : deg;
}

double TiltDeg(const EllipseFit& ellipse) {
  if (!(ellipse.semi_major_px > 0.0)) return 0.0;
  const double ratio = std::clamp(ellipse.semi_minor_px / ellipse.semi_major_px, 0.0, 1.0);
  return std::acos(ratio) * 180.0 / kPi;
}

double AngleDifferenceDeg(double a_deg, double b_deg) {
  const double d = std::fmod(std::abs(a_deg - b_deg), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

double EllipseRegionIoU(const EllipseFit& ellipse, const cv::Mat& region_mask, const cv::Rect& roi) {
  // Canvas covering both the ROI and the ellipse's bounding box.
  const double a = ellipse.semi_major_px;
  cv::Rect box(static_cast<int>(std::floor(ellipse.centre.x - a)) - 1,
               static_cast<int>(std::floor(ellipse.centre.y - a)) - 1,
               static_cast<int>(2 * a) + 3, static_cast<int>(2 * a) + 3);
  const cv::Rect canvas_rect = box | roi;
  if (canvas_rect.area() <= 0 || canvas_rect.area() > 16 * 1024 * 1024) return 0.0;
  cv::Mat drawn = cv::Mat::zeros(canvas_rect.size(), CV_8UC1);
  const cv::Point2f centre(static_cast<float>(ellipse.centre.x - canvas_rect.x),
                           static_cast<float>(ellipse.centre.y - canvas_rect.y));
  cv::ellipse(drawn, cv::RotatedRect(centre, cv::Size2f(2 * a, 2 * ellipse.semi_minor_px), ellipse.angle_deg),
              cv::Scalar(255), cv::FILLED);
  cv::Mat region = cv::Mat::zeros(canvas_rect.size(), CV_8UC1);
  region_mask.copyTo(region(cv::Rect(roi.tl() - canvas_rect.tl(), roi.size())));
  const double inter = cv::countNonZero(drawn & region);
  const double uni = cv::countNonZero(drawn | region);
  return uni > 0.0 ? inter / uni : 0.0;
}

}  // namespace anthesis::vision
