// Paper C: flowers located from two views of one camera moved by the gantry (see
// flower_locator.h).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/flower_locator.h"
#include "vision/internal/detection_steps.h"
#include "vision/internal/locator_common.h"
#include "vision/internal/parallel.h"

namespace anthesis::vision {

using internal::CovarianceInLeft;
using internal::FromDetection;
using internal::kNaN3;
using internal::kPi;
using internal::LabelImage;
using internal::MonocularAxis;
using internal::MonocularAxisOf;
using internal::NearestOnAxis;
using internal::RectifiedRay;
using internal::TiltDeg;

namespace {

// Context (px) a matcher reads around a ROI beyond its disparity range: the crop of
// StereoMatcher::ComputeInRoisInto (the census and aggregation windows, 2 px, the SGM run-in)
// and the census window's border, which comes from the pixels around the crop.
int RoiContextPx(const DisparityOptions& o) {
  const int run_in = o.method == DisparityMethod::kSgm ? o.sgm_run_in_px : 0;
  return 2 * (std::max(o.census_width, o.census_height) / 2) + o.aggregation_window / 2 + 2 + run_in;
}

// Rectified around each ROI beyond what the matchers read (px): against rounding.
constexpr int kRectifySlackPx = 4;

// How the mask's pixels with a valid disparity compare with the second rectified view at
// (x - d, y): their mean colours. Means, not single pixels: a dark pistil core is as dark as a
// shaded leaf pixel by pixel, but the region's mix of ring and core is not.
struct SecondViewColour {
  int pixels = 0;                 // pixels compared
  double brightness_diff = 0.0;   // |mean grey level, first - second|
  double brightness = 0.0;        // the brighter of the two means
  double chromaticity_diff = 0.0; // L1 distance of the means' chromaticities (channel / sum)
};

SecondViewColour CompareWithSecondView(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity,
                                       const cv::Rect& roi, const cv::Mat& mask) {
  const int channels = left.channels();
  double sum_left[3] = {0.0, 0.0, 0.0};
  double sum_right[3] = {0.0, 0.0, 0.0};
  SecondViewColour out;
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const float* d = disparity.ptr<float>(roi.y + y) + roi.x;
    const uint8_t* l = left.ptr<uint8_t>(roi.y + y);
    const uint8_t* r = right.ptr<uint8_t>(roi.y + y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] == 0 || !std::isfinite(d[x])) continue;
      const int xl = roi.x + x;
      const int xr = static_cast<int>(std::lround(xl - d[x]));
      if (xr < 0 || xr >= right.cols) continue;
      ++out.pixels;
      for (int c = 0; c < channels; ++c) {
        sum_left[c] += l[xl * channels + c];
        sum_right[c] += r[xr * channels + c];
      }
    }
  }
  if (out.pixels == 0) return out;
  double total_left = 0.0;
  double total_right = 0.0;
  for (int c = 0; c < channels; ++c) {
    total_left += sum_left[c];
    total_right += sum_right[c];
  }
  const double grey_left = total_left / (out.pixels * channels);
  const double grey_right = total_right / (out.pixels * channels);
  out.brightness_diff = std::abs(grey_left - grey_right);
  out.brightness = std::max(grey_left, grey_right);
  if (channels > 1 && total_left > 0.0 && total_right > 0.0) {
    for (int c = 0; c < channels; ++c) out.chromaticity_diff += std::abs(sum_left[c] / total_left - sum_right[c] / total_right);
  }
  return out;
}

// Weighted mean of two unit axes by 1 / sigma^2 (sigmas in rad); when they are more than
// 45 deg apart one of them is wrong: the one with the smaller error is kept.
Eigen::Vector3d FuseAxes(const Eigen::Vector3d& a, double sigma_a, const Eigen::Vector3d& b, double sigma_b,
                         double* sigma) {
  if (a.dot(b) < std::cos(kPi / 4.0)) {
    *sigma = std::min(sigma_a, sigma_b);
    return sigma_a <= sigma_b ? a : b;
  }
  const double wa = 1.0 / (sigma_a * sigma_a);
  const double wb = 1.0 / (sigma_b * sigma_b);
  *sigma = 1.0 / std::sqrt(wa + wb);
  return (wa * a + wb * b).normalized();
}

// A pair that RectifiedStereo::Rectify refuses (sizes: each other's and the cameras'), with
// its message, before any work.
Status CheckPairForRectify(const RectifiedStereo& stereo, const cv::Mat& first, const cv::Mat& second) {
  const cv::Size camera(stereo.left_camera().width, stereo.left_camera().height);
  if (first.empty() || second.empty() || first.size() != camera || second.size() != first.size()) {
    cv::Mat left;
    cv::Mat right;
    return stereo.Rectify(first, second, left, right);
  }
  return Status::Ok();
}

// Grey (CV_8UC1) of a BGR or grey image, into `grey` (the image itself when it is grey).
void ToGrey(const cv::Mat& image, cv::Mat& grey) {
  if (image.type() == CV_8UC3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
}

// The second view rectified whole, in grey and in grey at half size (as FlowerLocator's grey
// pairs make them).
Status RectifySecondView(const RectifiedStereo& stereo, const cv::Mat& second, cv::Mat& rectified, cv::Mat& grey,
                         cv::Mat& half) {
  try {
    if (stereo.identity()) {
      rectified = second;
    } else {
      rectified.create(stereo.image_size(), second.type());
      ANTHESIS_RETURN_IF_ERROR(
          stereo.RectifyRegionInto(true, second, cv::Rect(cv::Point(0, 0), stereo.image_size()), rectified));
    }
    ToGrey(rectified, grey);
    cv::resize(grey, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("second view rectification failed: ") + e.what());
  }
  return Status::Ok();
}

// Rows per job of RectifyAround: a merged region is remapped in bands of this many rows, so
// the two cores share even a single region.
constexpr int kRectifyBandRows = 32;

// The first view (and the second, when `second` is given) rectified only inside the merged
// `regions` (as RectifiedStereo::RectifyRegions: 0 elsewhere), with its grey version (as
// cv::cvtColor of the rectified view: 0 outside the regions), on up to `threads` workers in
// bands of rows; `side` runs as one more job. An identity rig keeps the views themselves.
Status RectifyAround(const RectifiedStereo& stereo, const cv::Mat& first, const cv::Mat* second,
                     const std::vector<cv::Rect>& regions, int threads, cv::Mat& left, cv::Mat& left_grey,
                     cv::Mat& right, cv::Mat& right_grey, const std::function<void()>& side) {
  try {
    if (stereo.identity()) {
      side();
      left = first;
      ToGrey(left, left_grey);
      if (second != nullptr) {
        right = *second;
        ToGrey(right, right_grey);
      }
      return Status::Ok();
    }
    const int views = second != nullptr ? 2 : 1;
    const cv::Mat* images[2] = {&first, second};
    cv::Mat* rectified[2] = {&left, &right};
    cv::Mat* greys[2] = {&left_grey, &right_grey};
    for (int v = 0; v < views; ++v) {
      if (images[v]->size() != first.size() || images[v]->type() != first.type() ||
          (first.type() != CV_8UC3 && first.type() != CV_8UC1)) {
        return MakeError(ErrorCode::kInvalidArgument, "views to rectify must be BGR or grey images of one size and type");
      }
      rectified[v]->create(stereo.image_size(), first.type());
      rectified[v]->setTo(cv::Scalar::all(0));
      if (first.type() == CV_8UC3) {
        greys[v]->create(stereo.image_size(), CV_8UC1);
        greys[v]->setTo(cv::Scalar::all(0));
      } else {
        *greys[v] = *rectified[v];
      }
    }
    struct Band {
      int view;
      cv::Rect rect;
    };
    std::vector<Band> bands;
    for (int v = 0; v < views; ++v) {
      for (const cv::Rect& r : stereo.MergedRegions(regions)) {
        for (int y = r.y; y < r.br().y; y += kRectifyBandRows) {
          bands.push_back({v, cv::Rect(r.x, y, r.width, std::min(kRectifyBandRows, r.br().y - y))});
        }
      }
    }
    // Job 0 is the side step, then the bands, widest first.
    std::stable_sort(bands.begin(), bands.end(), [](const Band& a, const Band& b) { return a.rect.area() > b.rect.area(); });
    std::vector<Status> statuses(bands.size() + 1, Status::Ok());
    std::atomic<size_t> next{0};
    const int jobs = static_cast<int>(bands.size()) + 1;
    internal::RunWorkers(internal::WorkerCount(threads, jobs), [&](int) {
      for (size_t j = next++; j < statuses.size(); j = next++) {
        try {
          if (j == 0) {
            side();
            continue;
          }
          const Band& b = bands[j - 1];
          statuses[j] = stereo.RectifyRegionInto(b.view == 1, *images[b.view], b.rect, *rectified[b.view]);
          if (statuses[j].ok() && first.type() == CV_8UC3) {
            cv::Mat grey_part = (*greys[b.view])(b.rect);
            cv::cvtColor((*rectified[b.view])(b.rect), grey_part, cv::COLOR_BGR2GRAY);
          }
        } catch (const cv::Exception& e) {
          statuses[j] = MakeError(ErrorCode::kInternal, std::string("rectification failed: ") + e.what());
        }
      }
    });
    for (const Status& s : statuses) ANTHESIS_RETURN_IF_ERROR(s);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("rectification failed: ") + e.what());
  }
  return Status::Ok();
}

}  // namespace

Expected<LocateResult> FlowerLocator::LocateTwoView(const cv::Mat& first, const cv::Mat& second,
                                                    DetectionResult* detections_out) {
  Stopwatch total;
  ANTHESIS_RETURN_IF_ERROR(CheckPairForRectify(stereo_, first, second));
  // The first view's detection and the rectification of the whole second view, in grey and
  // at half size too, on the two cores: the rectification beside the detection's frame-wide
  // step (about as long), then the detection's regions on both
  // (internal::DetectFlowersOnCores). The first view is rectified after the detection, only
  // around its flowers: inside the ROIs' surroundings the values are those of rectifying the
  // whole view, and the matchers read nothing beyond.
  RectifiedPair rectified;
  Status rectify_status = Status::Ok();
  double rectify_ms = 0.0;
  Stopwatch detect_watch;
  auto rectify = [&]() {
    Stopwatch watch;
    rectify_status = RectifySecondView(stereo_, second, rectified.right, rectified.grey.right, rectified.grey.half_right);
    rectify_ms = watch.ElapsedMs();
  };
  auto found = internal::DetectFlowersOnCores({first}, {&options_.detector}, 2, {rectify});
  const double detect_ms = detect_watch.ElapsedMs();
  if (!found.ok()) return found.error();
  ANTHESIS_RETURN_IF_ERROR(rectify_status);
  DetectionResult& detections = found->front();
  auto result = LocateTwoViewDetected(first, second, detections, &rectified);
  if (!result.ok()) return result;
  result->timings.detect_ms = detect_ms;
  result->timings.rectify_ms += rectify_ms;
  result->timings.total_ms = total.ElapsedMs();
  if (detections_out != nullptr) *detections_out = std::move(detections);
  return result;
}

Expected<LocateResult> FlowerLocator::LocateTwoView(const cv::Mat& first, const cv::Mat& second,
                                                    const DetectionResult& detections) {
  return LocateTwoViewDetected(first, second, detections, nullptr);
}

Expected<LocateResult> FlowerLocator::LocateTwoViewDetected(const cv::Mat& first, const cv::Mat& second,
                                                            const DetectionResult& detections,
                                                            const RectifiedPair* rectified) {
  Stopwatch total;
  ANTHESIS_RETURN_IF_ERROR(CheckPairForRectify(stereo_, first, second));
  LocateResult result;
  Stopwatch stage;
  // ROIs: each flower's rectified outline, with room for the pistil disc.
  const cv::Rect frame(cv::Point(0, 0), stereo_.image_size());
  std::vector<cv::Rect> rois;
  std::vector<int> roi_of(detections.flowers.size(), -1);
  for (size_t i = 0; i < detections.flowers.size(); ++i) {
    const FlowerDetection& f = detections.flowers[i];
    std::vector<cv::Point2f> corners;
    for (const cv::Point& p : f.contour) {
      const Eigen::Vector2d r = stereo_.LeftToRectified(Eigen::Vector2d(p.x, p.y));
      if (r.allFinite()) corners.emplace_back(static_cast<float>(r.x()), static_cast<float>(r.y()));
    }
    if (corners.empty()) continue;
    const cv::Rect roi = (cv::boundingRect(corners) + cv::Size(8, 8) - cv::Point(4, 4)) & frame;
    if (roi.area() == 0) continue;
    roi_of[i] = static_cast<int>(rois.size());
    rois.push_back(roi);
  }
  // Only what the matchers read is rectified: each ROI with the context of the full-size
  // passes' windows and run-in around it and their whole disparity range to its left, and the
  // same of the half-size coarse pass at twice its scale (+2 px: the halving's rounding and its
  // 2x2 blocks), in both views.
  const DisparityOptions& fine = two_view_matcher_.options();
  const DisparityOptions& coarse = coarse_matcher_.options();
  const int margin = std::max(RoiContextPx(fine), 2 * RoiContextPx(coarse) + 2) + kRectifySlackPx;
  const int reach = std::max(fine.max_disparity + RoiContextPx(fine),
                             2 * (coarse.max_disparity + RoiContextPx(coarse)) + 2) + kRectifySlackPx;
  std::vector<cv::Rect> needed;
  for (const cv::Rect& r : rois) {
    needed.push_back(cv::Rect(r.x - reach, r.y - margin, r.width + reach + margin, r.height + 2 * margin));
  }
  cv::Mat left;
  cv::Mat right;
  GreyPair grey;
  cv::Mat labels;
  if (rectified != nullptr) {
    right = rectified->right;
    grey.right = rectified->grey.right;
    grey.half_right = rectified->grey.half_right;
  }
  // The half-size grey of the first view (and of the second when it is made here): in
  // RoiDisparity, when the coarse pass needs it.
  ANTHESIS_RETURN_IF_ERROR(RectifyAround(stereo_, first, rectified == nullptr ? &second : nullptr, needed,
                                         options_.disparity.threads, left, grey.left, right, grey.right, [&]() {
                                           labels = stereo_.RectifyLeftMaskRegions(
                                               LabelImage(detections, first.size()), rois);
                                         }));
  result.timings.rectify_ms = stage.ElapsedMs();

  stage.Restart();
  if (!rois.empty()) {
    std::vector<int> roi_ids(rois.size(), 0);
    for (size_t i = 0; i < detections.flowers.size(); ++i) {
      if (roi_of[i] >= 0) roi_ids[roi_of[i]] = detections.flowers[i].id;
    }
    std::vector<DisparityRoi> open;
    for (const cv::Rect& r : rois) open.push_back({r, -1, -1});
    auto d = RoiDisparity(left, right, labels, open, roi_ids, &grey, &two_view_matcher_);
    if (!d.ok()) return d.error();
    result.rectified_disparity = *d;
  } else {
    result.rectified_disparity = cv::Mat(left.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  }
  result.timings.disparity_ms = stage.ElapsedMs();

  stage.Restart();
  const cv::Mat& disparity = result.rectified_disparity;
  // Each flower from the shared disparity map alone (depth, plane, axes): the flowers split
  // between the cores, each taking the next one, and kept in detection order.
  auto locate_one = [&](size_t i) -> LocatedFlower {
    const FlowerDetection& f = detections.flowers[i];
    LocatedFlower out = FromDetection(f);
    if (roi_of[i] < 0) {
      out.reason = "flower outside the rectified view";
      return out;
    }
    const cv::Rect roi = rois[roi_of[i]];
    const cv::Mat own = labels(roi) == f.id;
    // The pistil region: a disc around A (or B when no pistil was found), inside the flower.
    const Eigen::Vector2d a_px = f.pistil_found ? out.pistil_px : out.centre_px;
    const Eigen::Vector2d a = stereo_.LeftToRectified(a_px);
    const double radius = std::clamp(options_.pistil_radius_fraction * f.ellipse.semi_minor_px, 3.0, 15.0);
    cv::Mat disc(roi.size(), CV_8UC1, cv::Scalar(0));
    cv::circle(disc, cv::Point(static_cast<int>(std::lround(a.x())) - roi.x, static_cast<int>(std::lround(a.y())) - roi.y),
               static_cast<int>(std::lround(radius)), cv::Scalar(255), cv::FILLED);
    disc &= own;
    auto region = RobustRegionDisparity(disparity(roi), disc, options_.region_depth);
    if (!region.ok()) {
      out.reason = "no depth at the pistil: " + region.error().message;
      return out;
    }
    // A depth at the end of the search range is the range's, not the flower's: it is nearer or
    // farther than the working range, or the second view does not see it.
    const double lo = options_.disparity.min_disparity;
    const double hi = options_.disparity.max_disparity;
    if (region->disparity_px < lo + 1.0 || region->disparity_px > hi - 1.0) {
      out.reason = "disparity at the limit of the search range (outside the working depths, or not seen in "
                   "the second view)";
      return out;
    }
    if (options_.second_view_check) {
      const SecondViewColour c = CompareWithSecondView(left, right, disparity, roi, disc);
      const bool brightness_ok =
          c.brightness_diff <= options_.second_view_tolerance + options_.second_view_gain * c.brightness;
      if (c.pixels > 0 && (!brightness_ok || c.chromaticity_diff > options_.second_view_max_chromaticity_diff)) {
        char what[160];
        std::snprintf(what, sizeof what,
                      "pistil hidden in the second view (its colour there differs: %.0f grey levels, chromaticity %.2f)",
                      c.brightness_diff, c.chromaticity_diff);
        out.reason = what;
        return out;
      }
    }
    auto pistil = stereo_.RectifiedToLeft(a, region->disparity_px);
    if (!pistil.ok()) {
      out.reason = "no depth at the pistil: " + pistil.error().message;
      return out;
    }
    out.status = LocateStatus::kLocated;
    out.pistil_mm = *pistil;
    out.disparity_px = region->disparity_px;
    out.disparity_sigma_px = region->sigma_px;
    out.disparity_pixels = region->inliers;
    out.pistil_covariance_mm2 = CovarianceInLeft(stereo_, a, region->disparity_px, options_.pixel_sigma_px,
                                                 region->sigma_px, options_.baseline_sigma_mm);
    out.depth_sigma_mm = std::sqrt(out.pistil_covariance_mm2(2, 2));

    // Growth axis: plane through the outer petal band, which lies near the petal-tip ring
    // whatever part of the flower is hidden.
    const double flower_radius = std::sqrt(static_cast<double>(cv::countNonZero(own)) / kPi);
    const int band = std::max(2, static_cast<int>(std::lround(options_.petal_band_fraction * flower_radius)));
    cv::Mat outer;
    cv::Mat inner;
    cv::erode(own, outer, cv::Mat(), cv::Point(-1, -1), options_.boundary_px);
    cv::erode(outer, inner, cv::Mat(), cv::Point(-1, -1), band);
    const cv::Mat band_mask = outer & ~inner;
    std::vector<Eigen::Vector3d> points;
    const cv::Mat d_roi = disparity(roi);
    const int step = std::max(1, static_cast<int>(std::sqrt(cv::countNonZero(band_mask) / 600.0)));
    for (int y = 0; y < band_mask.rows; y += step) {
      for (int x = 0; x < band_mask.cols; x += step) {
        if (band_mask.at<uint8_t>(y, x) == 0) continue;
        const float dv = d_roi.at<float>(y, x);
        if (!std::isfinite(dv) || dv <= 0.0f) continue;
        auto p = stereo_.RectifiedToLeft(Eigen::Vector2d(roi.x + x, roi.y + y), dv);
        if (p.ok()) points.push_back(*p);
      }
    }
    Eigen::Vector3d axis = kNaN3;
    double axis_sigma = std::nan("");
    if (static_cast<int>(points.size()) >= options_.min_plane_points) {
      auto plane = FitPlaneRobust(points);
      if (plane.ok() && plane->rms_mm <= options_.max_plane_rms_mm) {
        axis = plane->normal;
        if (axis.dot(-plane->centroid) < 0.0) axis = -axis;  // the side the camera sees
        out.axis_source = AxisSource::kPetalPlane;
        // Normal error ~ sqrt(2) rms / (R sqrt(N)) for N points on a ring of radius R, with
        // neighbouring disparities sharing their matching window (as for the pistil depth).
        const double radius_mm = flower_radius * out.pistil_mm.z() / stereo_.rig().focal_px;
        const double independent = std::max(1.0, plane->inliers * step * step / options_.region_depth.correlated_pixels);
        axis_sigma = std::sqrt(2.0) * std::max(plane->rms_mm, 0.1) / (std::max(radius_mm, 1.0) * std::sqrt(independent));
      }
    }
    const MonocularAxis mono = MonocularAxisOf(f, options_.detector.growth);
    if (options_.axis_mode != AxisMode::kStereo && mono.axis.allFinite()) {
      if (options_.axis_mode == AxisMode::kFused && axis.allFinite()) {
        axis = FuseAxes(axis, axis_sigma, mono.axis, mono.sigma_rad, &axis_sigma);
        out.axis_source = AxisSource::kFused;
      } else {
        axis = mono.axis;
        axis_sigma = mono.sigma_rad;
        out.axis_source = AxisSource::kMonocular;
      }
    }
    if (axis.allFinite()) out.axis_sigma_deg = axis_sigma * 180.0 / kPi;
    if (!axis.allFinite()) {
      axis = EllipseGrowthAxis(stereo_, out.pistil_px, out.centre_px, f.tilt_deg);
      if (axis.allFinite()) out.axis_source = AxisSource::kEllipse;
    }
    if (axis.allFinite()) {
      out.growth_axis = axis;
      out.tilt_deg = TiltDeg(out.pistil_mm, axis);
      const Eigen::Vector3d ray_b = stereo_.rect_from_left().transpose() *
                                    RectifiedRay(stereo_, stereo_.LeftToRectified(out.centre_px));
      out.centre_mm = NearestOnAxis(out.pistil_mm, axis, ray_b);
    }
    return out;
  };
  std::vector<LocatedFlower> located(detections.flowers.size());
  std::atomic<size_t> next{0};
  internal::RunWorkers(internal::WorkerCount(options_.disparity.threads, static_cast<int>(located.size())), [&](int) {
    for (size_t i = next++; i < located.size(); i = next++) located[i] = locate_one(i);
  });
  result.flowers = std::move(located);
  result.timings.locate_ms = stage.ElapsedMs();
  for (const LocatedFlower& f : result.flowers) result.matched += f.status == LocateStatus::kLocated ? 1 : 0;
  result.timings.total_ms = total.ElapsedMs();
  return result;
}

}  // namespace anthesis::vision
