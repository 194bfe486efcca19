#include "vision/keypoints.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"
#include "vision/internal/pistil_inputs.h"
#include "vision/internal/rounding.h"

namespace anthesis::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Centre of a circle through the outline of a dark blob: rays from `seed` (ROI coordinates),
// each giving the point of steepest dark-to-bright rise within [0.4 radius, 2 max_radius + 1],
// then a RANSAC circle of radius [0.5 radius, max_radius] and an algebraic fit of its inliers.
// max_radius > radius lets a blob that is only the shaded crescent of a larger, half-lit
// stigma find the whole stigma's outline. Returns false when the outline is not a credible
// circle.
bool FitStigmaCircle(const cv::Mat& grey_f, const cv::Mat& allowed, const cv::Point2d& seed, double radius,
                     double max_radius, cv::Point2d* centre) {
  constexpr int kRays = 48;
  std::vector<cv::Point2d> edge;
  max_radius = std::max(max_radius, 2.0 * radius);
  const double r0 = 0.4 * radius;
  const double r1 = std::max(2.2 * radius, 2.0 * max_radius) + 1.0;
  const double step = 0.25;
  auto sample = [&](double x, double y, float* v) {
    if (x < 0 || y < 0 || x > grey_f.cols - 1.001 || y > grey_f.rows - 1.001) return false;
    const int ix = static_cast<int>(x);
    const int iy = static_cast<int>(y);
    const float fx = static_cast<float>(x - ix);
    const float fy = static_cast<float>(y - iy);
    const float* r0p = grey_f.ptr<float>(iy);
    const float* r1p = grey_f.ptr<float>(iy + 1);
    *v = (1 - fy) * ((1 - fx) * r0p[ix] + fx * r0p[ix + 1]) + fy * ((1 - fx) * r1p[ix] + fx * r1p[ix + 1]);
    return true;
  };
  std::vector<double> strengths;
  for (int k = 0; k < kRays; ++k) {
    const double th = 2.0 * kPi * k / kRays;
    const cv::Point2d dir(std::cos(th), std::sin(th));
    double best = 0.0;
    double best_r = -1.0;
    float prev = 0.f;
    bool have_prev = false;
    for (double r = r0; r <= r1; r += step) {
      const cv::Point2d p = seed + dir * r;
      float v = 0.f;
      if (!sample(p.x, p.y, &v)) break;
      // sample() checked 0 <= p; the libm lround was 2.8 M of a cantaloupe frame's 60 M
      // detection instructions.
      const cv::Point ip(internal::RoundNonNegative(p.x), internal::RoundNonNegative(p.y));
      if (allowed.at<uint8_t>(ip) == 0) break;  // left the flower
      if (have_prev && v - prev > best) {
        best = v - prev;
        best_r = r - 0.5 * step;
      }
      prev = v;
      have_prev = true;
    }
    if (best_r > 0.0) {
      edge.push_back(seed + dir * best_r);
      strengths.push_back(best);
    }
  }
  if (edge.size() < kRays / 2) return false;
  // Weak steps are shading inside the stigma or petal texture, not its outline.
  std::vector<double> sorted = strengths;
  std::sort(sorted.begin(), sorted.end());
  const double floor = 0.35 * sorted[sorted.size() * 3 / 4];
  std::vector<cv::Point2d> pts;
  for (size_t i = 0; i < edge.size(); ++i) {
    if (strengths[i] >= floor) pts.push_back(edge[i]);
  }
  auto fit = [](const std::vector<cv::Point2d>& q, cv::Point2d* c, double* rad) {
    // Kasa fit: x^2 + y^2 + D x + E y + F = 0, least squares.
    cv::Mat a(static_cast<int>(q.size()), 3, CV_64F);
    cv::Mat b(static_cast<int>(q.size()), 1, CV_64F);
    for (size_t i = 0; i < q.size(); ++i) {
      a.at<double>(static_cast<int>(i), 0) = q[i].x;
      a.at<double>(static_cast<int>(i), 1) = q[i].y;
      a.at<double>(static_cast<int>(i), 2) = 1.0;
      b.at<double>(static_cast<int>(i), 0) = -(q[i].x * q[i].x + q[i].y * q[i].y);
    }
    cv::Mat x;
    if (!cv::solve(a, b, x, cv::DECOMP_SVD)) return false;
    *c = {-x.at<double>(0) / 2.0, -x.at<double>(1) / 2.0};
    const double r2 = c->x * c->x + c->y * c->y - x.at<double>(2);
    if (!(r2 > 0.0)) return false;
    *rad = std::sqrt(r2);
    return true;
  };
  if (pts.size() < kRays / 2) return false;
  // RANSAC over point triples (deterministic: every 7th triple of a fixed stride), so a cast
  // shadow or a bright highlight that bends part of the outline does not pull the circle.
  const double tolerance = std::max(0.75, 0.1 * radius);
  auto circle3 = [](const cv::Point2d& p1, const cv::Point2d& p2, const cv::Point2d& p3, cv::Point2d* c, double* r) {
    const double d = 2.0 * (p1.x * (p2.y - p3.y) + p2.x * (p3.y - p1.y) + p3.x * (p1.y - p2.y));
    if (std::abs(d) < 1e-9) return false;
    const double s1 = p1.dot(p1), s2 = p2.dot(p2), s3 = p3.dot(p3);
    *c = {(s1 * (p2.y - p3.y) + s2 * (p3.y - p1.y) + s3 * (p1.y - p2.y)) / d,
          (s1 * (p3.x - p2.x) + s2 * (p1.x - p3.x) + s3 * (p2.x - p1.x)) / d};
    *r = cv::norm(p1 - *c);
    return true;
  };
  const int n = static_cast<int>(pts.size());
  size_t best_count = 0;
  cv::Point2d c;
  double rad = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int step : {n / 3, n / 4}) {
      const int j = (i + std::max(1, step)) % n;
      const int k = (i + 2 * std::max(1, step)) % n;
      cv::Point2d cc;
      double rr = 0.0;
      if (!circle3(pts[i], pts[j], pts[k], &cc, &rr)) continue;
      if (rr < 0.5 * radius || rr > max_radius) continue;
      size_t count = 0;
      for (const auto& p : pts) count += std::abs(cv::norm(p - cc) - rr) < tolerance ? 1 : 0;
      if (count > best_count) {
        best_count = count;
        c = cc;
        rad = rr;
      }
    }
  }
  if (best_count < static_cast<size_t>(kRays) / 3) return false;
  std::vector<cv::Point2d> inliers;
  for (const auto& p : pts) {
    if (std::abs(cv::norm(p - c) - rad) < tolerance) inliers.push_back(p);
  }
  if (inliers.size() < static_cast<size_t>(kRays) / 3 || !fit(inliers, &c, &rad)) return false;
  if (rad < 0.6 * radius || rad > max_radius || cv::norm(c - seed) > std::max(radius, rad)) return false;
  *centre = c;
  return true;
}

// The darkest part of a blob (CV_8UC1 0/255, grey_f's size): its pixels at or below the
// quantile of their grey levels, opened by a 3x3 disc, the largest 8-connected piece. The
// blob is left as it is when nothing survives the opening.
void DarkestCore(const cv::Mat& grey_f, double quantile, cv::Mat* blob) {
  std::vector<float> levels;
  for (int y = 0; y < blob->rows; ++y) {
    const uint8_t* b = blob->ptr<uint8_t>(y);
    const float* g = grey_f.ptr<float>(y);
    for (int x = 0; x < blob->cols; ++x) {
      if (b[x] != 0) levels.push_back(g[x]);
    }
  }
  if (levels.empty()) return;
  const size_t k = std::min(levels.size() - 1, static_cast<size_t>(quantile * static_cast<double>(levels.size())));
  std::nth_element(levels.begin(), levels.begin() + static_cast<std::ptrdiff_t>(k), levels.end());
  cv::Mat core = *blob & (grey_f <= levels[k]);
  cv::morphologyEx(core, core, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  cv::Mat labels;
  cv::Mat stats;
  cv::Mat centroids;
  const int n = cv::connectedComponentsWithStats(core, labels, stats, centroids, 8, CV_32S);
  int best = 0;
  for (int i = 1; i < n; ++i) {
    if (best == 0 || stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
  }
  if (best == 0) return;
  *blob = labels == best;
}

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
                  std::isfinite(darker_fraction) && darker_fraction >= 0.0 && darker_fraction <= 1.0 &&
                  boundary_px >= 0 && boundary_px <= 50 && open_radius_px >= 0 &&
                  open_radius_px <= 20 && min_area_px >= 1 && std::isfinite(max_area_fraction) &&
                  max_area_fraction > 0.0 && max_area_fraction <= 1.0 &&
                  std::isfinite(max_offset_fraction) && max_offset_fraction > 0.0 &&
                  std::isfinite(max_stigma_radius_fraction) && max_stigma_radius_fraction > 0.0 &&
                  max_stigma_radius_fraction <= 2.0 && std::isfinite(closeness_width) && closeness_width > 0.0 &&
                  std::isfinite(contrast_power) && contrast_power >= 0.0 && contrast_power <= 4.0 &&
                  std::isfinite(core_below_circularity) && core_below_circularity >= 0.0 &&
                  core_below_circularity <= 1.0 && std::isfinite(core_quantile) && core_quantile > 0.0 &&
                  core_quantile < 1.0;
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "pistil options out of range (blur sigma 0..20 px, window fraction 0..5, "
                     "darker_by 0..255, boundary 0..50 px, open radius 0..20 px, min area >= 1, "
                     "max area fraction 0..1, max offset fraction > 0, closeness width > 0, contrast power "
                     "0..4, core circularity 0..1, core quantile in (0, 1); no NaN)");
  }
  return Status::Ok();
}

Expected<PistilResult> FindPistil(const cv::Mat& image_bgr, const cv::Mat& region_mask,
                                  const cv::Rect& roi, const PistilOptions& options,
                                  const std::optional<PistilPrior>& prior) {
  auto candidates = FindPistilCandidates(image_bgr, region_mask, roi, options, prior);
  if (!candidates.ok()) return candidates.error();
  if (candidates->empty()) return PistilResult{};
  return std::move(candidates->front());
}

Expected<std::vector<PistilResult>> FindPistilCandidates(const cv::Mat& image_bgr, const cv::Mat& region_mask,
                                                         const cv::Rect& roi, const PistilOptions& options,
                                                         const std::optional<PistilPrior>& prior) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(internal::CheckPistilSearchInputs(image_bgr, region_mask, roi, prior));
  try {
    std::vector<PistilResult> results;
    const double area = cv::countNonZero(region_mask);
    if (area < 4 * options.min_area_px) return results;  // too small to hold a pistil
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
    cv::Mat margin = cv::min(local_mean * options.darker_fraction, options.darker_by);
    cv::Mat darker = grey_f < (local_mean - margin);
    cv::Mat interior = region_mask.clone();
    if (options.boundary_px > 0) {
      cv::erode(region_mask, interior,
                cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                          cv::Size(2 * options.boundary_px + 1, 2 * options.boundary_px + 1)),
                cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    }
    cv::Mat pistil = darker & interior;
    if (prior) {
      cv::Mat reach = cv::Mat::zeros(pistil.size(), CV_8UC1);
      const cv::Point2d c = prior->centre - cv::Point2d(roi.tl());
      cv::circle(reach, cv::Point(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y))),
                 static_cast<int>(std::lround(prior->radius_px)), cv::Scalar(255), cv::FILLED);
      pistil &= reach;
    }
    // Erode/dilate (paper C) to drop thin dark lines between petals and single noisy pixels.
    if (options.open_radius_px > 0) {
      const int r = options.open_radius_px;
      cv::morphologyEx(pistil, pistil, cv::MORPH_OPEN,
                       cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(pistil, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    const cv::Moments region_moments = cv::moments(region_mask, true);
    const cv::Point2d region_centre = prior ? prior->centre - cv::Point2d(roi.tl())
                                            : cv::Point2d(region_moments.m10 / region_moments.m00,
                                                          region_moments.m01 / region_moments.m00);
    cv::Mat allowed;  // where the refined stigma circle may lie: the flower mask dilated by 2 px
    for (auto& contour : contours) {
      const cv::Moments m = cv::moments(contour);
      // Small contours: contourArea underestimates; count their pixels' bounding area instead.
      const double contour_area = std::max(m.m00, static_cast<double>(contour.size()));
      if (contour_area < options.min_area_px || contour_area > options.max_area_fraction * area) continue;
      const cv::Point2d centre = m.m00 > 0.0 ? cv::Point2d(m.m10 / m.m00, m.m01 / m.m00)
                                             : cv::Point2d(cv::mean(contour)[0], cv::mean(contour)[1]);
      if (cv::norm(centre - region_centre) > options.max_offset_fraction * radius) continue;
      PistilResult result;
      result.found = true;
      result.point = centre + cv::Point2d(roi.x, roi.y);
      result.circularity = contour.size() < 5 ? 0.5 : Circularity(contour, m.m00);
      result.area_px = contour_area;
      // Contrast: how much darker the blob is than the petal mean around it.
      cv::Mat blob = cv::Mat::zeros(grey_f.size(), CV_8UC1);
      cv::drawContours(blob, std::vector<std::vector<cv::Point>>{contour}, 0, cv::Scalar(255), cv::FILLED);
      const double blob_mean = cv::mean(grey_f, blob)[0];
      const double around_mean = cv::mean(local_mean, blob)[0];
      result.contrast = around_mean > 0.0 ? std::clamp(1.0 - blob_mean / around_mean, 0.0, 1.0) : 0.0;
      const double offset = cv::norm(centre - region_centre) / radius;
      result.score = result.circularity * std::pow(result.contrast, options.contrast_power) *
                     std::exp(-offset * offset / options.closeness_width);
      // A blob that is not round is the stigma merged with a shadow or a dark fold: the
      // stigma is its thickest part, the centre of the largest inscribed disc.
      cv::Point2d seed = centre;
      double seed_radius = std::sqrt(std::max(contour_area, 1.0) / kPi);
      if (result.circularity < options.inscribed_below_circularity) {
        // Session 11: a ragged blob's darkest part (DarkestCore) instead of the whole blob.
        if (result.circularity < options.core_below_circularity) {
          DarkestCore(grey_f, options.core_quantile, &blob);
          const cv::Moments c = cv::moments(blob, true);
          if (c.m00 > 0.0) {  // a thin core: its centroid
            seed = {c.m10 / c.m00, c.m01 / c.m00};
            seed_radius = std::sqrt(c.m00 / kPi);
            result.point = seed + cv::Point2d(roi.x, roi.y);
          }
        }
        cv::Mat dist;
        cv::distanceTransform(blob, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
        double top = 0.0;
        cv::minMaxLoc(dist, nullptr, &top);
        if (top >= 1.5) {
          const cv::Moments ridge = cv::moments(dist >= top - 0.5, true);
          if (ridge.m00 > 0.0) {
            seed = {ridge.m10 / ridge.m00, ridge.m01 / ridge.m00};
            seed_radius = top;
            result.point = seed + cv::Point2d(roi.x, roi.y);
          }
        }
      }
      if (options.refine_circle) {
        cv::Point2d refined;
        // The same for every candidate: made once, for the first one refined.
        if (allowed.empty()) cv::dilate(region_mask, allowed, cv::Mat(), cv::Point(-1, -1), 2);
        // A stigma is at most about half the flower's radius across.
        if (FitStigmaCircle(grey_f, allowed, seed, seed_radius, options.max_stigma_radius_fraction * radius,
                            &refined)) {
          result.point = refined + cv::Point2d(roi.x, roi.y);
          result.refined = true;
        }
      }
      result.contour = std::move(contour);
      for (auto& p : result.contour) p += roi.tl();
      results.push_back(std::move(result));
    }
    const bool by_circularity = options.most_circular;
    std::stable_sort(results.begin(), results.end(), [by_circularity](const PistilResult& a, const PistilResult& b) {
      return by_circularity ? a.circularity > b.circularity : a.score > b.score;
    });
    return results;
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

namespace {

// FindPetalTips about a given centre (the ellipse's).
std::optional<PetalTips> TipsAbout(const std::vector<cv::Point>& contour, const EllipseFit& ellipse, int petals,
                                   double window_deg, double min_tip_ratio) {
  if (petals < 3 || contour.size() < static_cast<size_t>(4 * petals) || !(ellipse.semi_minor_px > 0.0)) {
    return std::nullopt;
  }
  const double th = ellipse.angle_deg * kPi / 180.0;
  const double c = std::cos(th);
  const double s = std::sin(th);
  const double squash = ellipse.semi_major_px / ellipse.semi_minor_px;
  std::vector<double> rho(contour.size());
  std::vector<double> ang(contour.size());
  double re = 0.0;
  double im = 0.0;
  for (size_t i = 0; i < contour.size(); ++i) {
    const double dx = contour[i].x - ellipse.centre.x;
    const double dy = contour[i].y - ellipse.centre.y;
    const double u = c * dx + s * dy;
    const double v = (-s * dx + c * dy) * squash;
    rho[i] = std::hypot(u, v);
    ang[i] = std::atan2(v, u);
    re += rho[i] * std::cos(petals * ang[i]);
    im += rho[i] * std::sin(petals * ang[i]);
  }
  const double phase = std::atan2(im, re);
  const double window = window_deg * kPi / 180.0;
  PetalTips out;
  std::vector<double> tip_rho;
  std::vector<double> tip_angle;
  for (int k = 0; k < petals; ++k) {
    const double direction = (phase + 2.0 * kPi * k) / petals;
    double best = -1.0;
    for (size_t i = 0; i < contour.size(); ++i) {
      if (std::abs(std::remainder(ang[i] - direction, 2.0 * kPi)) < window) best = std::max(best, rho[i]);
    }
    if (best <= 0.0) return std::nullopt;
    // Average the contour points within a pixel of the outermost one (pixel steps).
    cv::Point2d sum(0.0, 0.0);
    double angle_sum = 0.0;
    int n = 0;
    for (size_t i = 0; i < contour.size(); ++i) {
      const double d = std::remainder(ang[i] - direction, 2.0 * kPi);
      if (std::abs(d) < window && rho[i] >= best - squash) {
        sum += cv::Point2d(contour[i].x, contour[i].y);
        angle_sum += d;
        ++n;
      }
    }
    out.tips.push_back(sum / n);
    tip_rho.push_back(best);
    tip_angle.push_back(direction + angle_sum / n);
  }
  const double longest = *std::max_element(tip_rho.begin(), tip_rho.end());
  for (double r : tip_rho) {
    if (r < min_tip_ratio * longest) return std::nullopt;
  }
  const double spacing = 2.0 * kPi / petals;
  for (int k = 0; k < petals; ++k) {
    const double gap = std::remainder(tip_angle[(k + 1) % petals] - tip_angle[k], 2.0 * kPi);
    if (gap < 0.5 * spacing || gap > 1.5 * spacing) return std::nullopt;
  }
  for (const auto& t : out.tips) out.centre += t;
  out.centre /= static_cast<double>(petals);
  return out;
}

}  // namespace

std::optional<PetalTips> FindPetalTips(const std::vector<cv::Point>& contour, const EllipseFit& ellipse,
                                       int petals, double window_deg, double min_tip_ratio, int recentre_passes) {
  auto tips = TipsAbout(contour, ellipse, petals, window_deg, min_tip_ratio);
  for (int pass = 0; tips && pass < recentre_passes; ++pass) {
    EllipseFit recentred = ellipse;
    recentred.centre = tips->centre;
    auto again = TipsAbout(contour, recentred, petals, window_deg, min_tip_ratio);
    if (!again) break;
    tips = std::move(again);
  }
  return tips;
}

Status OrientationOptions::Validate() const {
  if (!(std::isfinite(keypoint_sigma_px) && keypoint_sigma_px > 0.0 && std::isfinite(axis_sigma_px) &&
        axis_sigma_px > 0.0 && std::isfinite(max_disagreement_sigmas) && max_disagreement_sigmas > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "orientation sigmas must be positive numbers");
  }
  return Status::Ok();
}

OrientationEstimate EstimateOrientation(const cv::Point2d& pistil, const EllipseFit& ellipse,
                                        const OrientationOptions& options) {
  constexpr double kDeg = 180.0 / kPi;
  OrientationEstimate arrow;
  arrow.orientation_deg = OrientationDeg(pistil, ellipse.centre);
  const double length = cv::norm(ellipse.centre - pistil);
  arrow.sigma_deg = length > 0.0 ? std::min(180.0, options.keypoint_sigma_px / length * kDeg) : 180.0;
  if (options.method == OrientationMethod::kArrow || !std::isfinite(arrow.orientation_deg)) return arrow;
  const double gap = ellipse.semi_major_px - ellipse.semi_minor_px;
  if (!(gap > 0.0)) return arrow;
  const double axis_sigma_deg = std::min(180.0, options.axis_sigma_px / gap * kDeg);
  // The minor axis direction on the side A -> B points to.
  double axis = std::fmod(ellipse.angle_deg + 90.0, 180.0);
  if (AngleDifferenceDeg(axis, arrow.orientation_deg) > 90.0) axis += 180.0;
  double diff = axis - arrow.orientation_deg;  // signed, wrapped to (-180, 180]
  diff = std::fmod(diff + 540.0, 360.0) - 180.0;
  const double combined = std::hypot(arrow.sigma_deg, axis_sigma_deg);
  if (std::abs(diff) > options.max_disagreement_sigmas * combined) return arrow;
  const double w_arrow = 1.0 / (arrow.sigma_deg * arrow.sigma_deg);
  const double w_axis = 1.0 / (axis_sigma_deg * axis_sigma_deg);
  OrientationEstimate fused;
  const double deg = arrow.orientation_deg + diff * w_axis / (w_arrow + w_axis);
  fused.orientation_deg = std::fmod(deg + 360.0, 360.0);
  fused.sigma_deg = 1.0 / std::sqrt(w_arrow + w_axis);
  return fused;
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
