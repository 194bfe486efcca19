#include "vision/internal/locator_common.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vision/internal/parallel.h"
#include "vision/triangulation.h"

namespace anthesis::vision::internal {

// Unit ray of a rectified pixel in the rectified frame (unmirrored).
Eigen::Vector3d RectifiedRay(const RectifiedStereo& s, Eigen::Vector2d p) {
  if (s.mirrored()) p.x() = s.image_size().width - 1 - p.x();
  const RectifiedRig& rig = s.rig();
  return Eigen::Vector3d((p.x() - rig.cx) / rig.focal_px, (p.y() - rig.cy) / rig.focal_px, 1.0).normalized();
}

// Angle (deg) between the axis and the direction from the point to the camera centre.
double TiltDeg(const Eigen::Vector3d& point, const Eigen::Vector3d& axis) {
  const double c = std::clamp(axis.dot(-point.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / kPi;
}

// The point of the line a + s n nearest to the ray t r (t > 0), or NaN when they are parallel.
Eigen::Vector3d NearestOnAxis(const Eigen::Vector3d& a, const Eigen::Vector3d& n, const Eigen::Vector3d& r) {
  const double b = n.dot(r);
  const double denom = 1.0 - b * b;
  if (denom < 1e-6) return kNaN3;
  const double s = (b * a.dot(r) - a.dot(n)) / denom;
  return a + s * n;
}

// 3x3 covariance of the point triangulated at rectified pixel p with disparity d, in the
// reference camera frame.
Eigen::Matrix3d CovarianceInLeft(const RectifiedStereo& s, Eigen::Vector2d p, double d, double pixel_sigma,
                                 double disparity_sigma, double baseline_sigma) {
  if (s.mirrored()) p.x() = s.image_size().width - 1 - p.x();
  const auto c = TriangulationCovariance(s.rig(), p, d, {pixel_sigma, disparity_sigma, baseline_sigma});
  if (!c.ok()) return Eigen::Matrix3d::Constant(std::nan(""));
  const Eigen::Matrix3d& r = s.rect_from_left();
  return r.transpose() * *c * r;
}

// Labels of the detections drawn from their contours (CV_16UC1), so every flower's own pixels
// are known even where flowers touch.
cv::Mat LabelImage(const DetectionResult& d, cv::Size size) {
  cv::Mat labels(size, CV_16UC1, cv::Scalar(0));
  for (const FlowerDetection& f : d.flowers) {
    if (f.contour.size() < 3) continue;
    cv::drawContours(labels, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(f.id), cv::FILLED);
  }
  return labels;
}

cv::Mat MaskedLabelImage(const DetectionResult& d, cv::Size size, const cv::Mat& mask) {
  CV_Assert(mask.type() == CV_8UC1 && mask.size() == size);
  cv::Mat labels(size, CV_16UC1, cv::Scalar(0));
  const cv::Rect frame(0, 0, size.width, size.height);
  // Each outline filled in order (later flowers over earlier ones), whole: OpenCV clips an
  // outline's edges at the image's border, so a fill into a smaller image differs along them.
  // An outline with no masked pixel in its box is skipped (all it would draw is cleared), and
  // only the boxes are cleared (a fill stays within its outline's box).
  std::vector<cv::Rect> drawn;
  for (const FlowerDetection& f : d.flowers) {
    if (f.contour.size() < 3) continue;
    const cv::Rect box = cv::boundingRect(f.contour) & frame;
    if (box.empty() || cv::countNonZero(mask(box)) == 0) continue;
    cv::drawContours(labels, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(f.id), cv::FILLED);
    drawn.push_back(box);
  }
  for (const cv::Rect& box : drawn) labels(box).setTo(0, mask(box) == 0);
  return labels;
}

// The detector's monocular growth axis (camera frame) and its expected error (rad): the
// image direction's error scaled by sin(tilt), and the tilt's from the outline's axis ratio
// (its noise grows with the outline's asymmetry; d tilt = d(b/a) / sin(tilt)).
MonocularAxis MonocularAxisOf(const FlowerDetection& f, const GrowthAxisOptions& o) {
  MonocularAxis m;
  if (!f.growth.valid || !f.growth.axis_in_camera || !std::isfinite(f.growth.orientation_deg)) return m;
  const cv::Vec3d& a = *f.growth.axis_in_camera;
  m.axis = Eigen::Vector3d(a[0], a[1], a[2]).normalized();
  const double tilt = f.growth.tilt_deg * kPi / 180.0;
  const double orientation_sigma = std::min(f.growth.sigma_deg, 180.0) * kPi / 180.0;
  const double ratio_sigma = o.axis_noise * (1.0 + o.asymmetry_gain * f.growth.asymmetry);
  const double tilt_sigma = std::min(ratio_sigma / std::max(std::sin(tilt), 0.2), 0.5);
  m.sigma_rad = std::hypot(std::sin(tilt) * orientation_sigma, tilt_sigma);
  return m;
}
LocatedFlower FromDetection(const FlowerDetection& f) {
  LocatedFlower out;
  out.id = f.id;
  out.bbox = f.bbox;
  out.pistil_px = Eigen::Vector2d(f.pistil.x, f.pistil.y);
  out.centre_px = Eigen::Vector2d(f.ellipse.centre.x, f.ellipse.centre.y);
  out.score = f.score;
  return out;
}

namespace {

// Rough cost of a split ROI's extra call (a full-size result map to allocate and fill, the
// cores' hand-overs), in the units of RoiCost: about a 5000-pixel crop at 16 disparities.
constexpr double kSeparateCallCost = 5000.0 * (16 + 8);

}  // namespace

double RoiCost(const DisparityRoi& roi, const DisparityOptions& o, cv::Size image) {
  const int lo = roi.min_disparity >= 0 ? std::max(roi.min_disparity, o.min_disparity) : o.min_disparity;
  const int hi = roi.max_disparity >= 0 ? std::min(roi.max_disparity, o.max_disparity) : o.max_disparity;
  const int run_in = o.method == DisparityMethod::kSgm ? 16 : 0;
  const int cx = o.census_width / 2 + o.aggregation_window / 2 + 2 + run_in;
  const int cy = o.census_height / 2 + o.aggregation_window / 2 + 2 + run_in;
  const cv::Rect r = roi.rect & cv::Rect(0, 0, image.width, image.height);
  const double width = std::min(image.width, r.width + (hi - lo) + 2 * cx);
  const double height = std::min(image.height, r.height + 2 * cy);
  return width * height * (hi - lo + 1 + 8);
}

size_t RoisToRunAlone(const std::vector<double>& sorted_costs) {
  const size_t n = sorted_costs.size();
  // Estimated schedule with the `alone` largest ROIs run alone: theirs halved, the rest by
  // the matcher's list scheduling (each next ROI to the core free first).
  auto schedule = [&](size_t alone) {
    double t = 0.0;
    for (size_t k = 0; k < alone; ++k) t += 0.5 * sorted_costs[k] + kSeparateCallCost;
    if (n - alone == 1) return t + 0.5 * sorted_costs[alone];  // a single ROI is split too
    double core[2] = {0.0, 0.0};
    for (size_t k = alone; k < n; ++k) *std::min_element(core, core + 2) += sorted_costs[k];
    return t + std::max(core[0], core[1]);
  };
  size_t alone = 0;
  if (n < 2) return alone;
  double best = schedule(0);
  for (size_t k = 1; k + 1 < n; ++k) {  // (n - 1 alone is all of them: the same as n - 2)
    const double t = schedule(k);
    if (t < best) {
      best = t;
      alone = k;
    }
  }
  return alone;
}

Status BalancedRoiDisparityInto(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                const std::vector<DisparityRoi>& rois, cv::Mat& disparity) {
  const DisparityOptions& o = matcher.options();
  const size_t n = rois.size();
  auto all_together = [&]() -> Status {
    auto all = matcher.ComputeInRoisInto(left, right, rois, disparity);
    return all.ok() ? Status::Ok() : Status(all.error());
  };
  if (n < 2 || WorkerCount(o.threads, 2) < 2) return all_together();
  std::vector<double> cost(n);
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) {
    cost[i] = RoiCost(rois[i], o, left.size());
    order[i] = i;
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return cost[a] > cost[b]; });
  std::vector<double> sorted_costs;
  for (size_t i : order) sorted_costs.push_back(cost[i]);
  const size_t alone = RoisToRunAlone(sorted_costs);
  if (alone == 0) return all_together();
  std::vector<bool> is_alone(n, false);
  for (size_t k = 0; k < alone; ++k) is_alone[order[k]] = true;
  std::vector<DisparityRoi> rest;
  for (size_t i = 0; i < n; ++i) {
    if (!is_alone[i]) rest.push_back(rois[i]);
  }
  // A ROI run alone that overlaps no other ROI can go straight into the map, in any order.
  const cv::Rect image(0, 0, left.cols, left.rows);
  bool alone_overlaps = false;
  for (size_t i = 0; i < n && !alone_overlaps; ++i) {
    for (size_t j = 0; j < n && !alone_overlaps; ++j) {
      alone_overlaps = i != j && is_alone[i] && !(rois[i].rect & rois[j].rect & image).empty();
    }
  }
  if (!alone_overlaps) {
    for (size_t k = 0; k < alone; ++k) {
      auto one = matcher.ComputeInRoisInto(left, right, std::vector<DisparityRoi>{rois[order[k]]}, disparity);
      if (!one.ok()) return one.error();
    }
    auto together = matcher.ComputeInRoisInto(left, right, rest, disparity);
    return together.ok() ? Status::Ok() : Status(together.error());
  }
  // Otherwise each ROI from the map it was computed in, copied in ROI order (later over earlier).
  std::vector<cv::Mat> maps;
  std::vector<size_t> map_of(n, 0);
  auto scratch = [&]() {
    cv::Mat m(left.size(), CV_32FC1);
    FillInvalidDisparity(m);
    return m;
  };
  for (size_t k = 0; k < alone; ++k) {
    maps.push_back(scratch());
    auto one = matcher.ComputeInRoisInto(left, right, std::vector<DisparityRoi>{rois[order[k]]}, maps.back());
    if (!one.ok()) return one.error();
    map_of[order[k]] = maps.size() - 1;
  }
  const size_t rest_map = maps.size();
  maps.push_back(scratch());
  auto together = matcher.ComputeInRoisInto(left, right, rest, maps.back());
  if (!together.ok()) return together.error();
  for (size_t i = 0; i < n; ++i) {
    if (!is_alone[i]) map_of[i] = rest_map;
  }
  for (size_t i = 0; i < n; ++i) {
    const cv::Rect r = rois[i].rect & image;
    maps[map_of[i]](r).copyTo(disparity(r));
  }
  return Status::Ok();
}

Expected<cv::Mat> BalancedRoiDisparity(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                       const std::vector<DisparityRoi>& rois) {
  if (left.empty()) return MakeError(ErrorCode::kInvalidArgument, "left image is empty");
  cv::Mat disparity(left.size(), CV_32FC1);
  FillInvalidDisparity(disparity);
  ANTHESIS_RETURN_IF_ERROR(BalancedRoiDisparityInto(matcher, left, right, rois, disparity));
  return disparity;
}

std::map<int, cv::Rect> LabelBoxes(const cv::Mat& labels) {
  // One look-up per run of equal labels along a row, zero runs skipped four pixels at a time
  // (a look-up per labelled pixel over the whole frame was 2 % of a binocular pair's work).
  struct Bounds {
    int x0, y0, x1, y1;  // inclusive
  };
  std::map<int, Bounds> bounds;
  const int cols = labels.cols;
  for (int y = 0; y < labels.rows; ++y) {
    const uint16_t* l = labels.ptr<uint16_t>(y);
    int x = 0;
    while (x < cols) {
      for (uint64_t four = 0; x + 4 <= cols; x += 4) {
        std::memcpy(&four, l + x, sizeof four);
        if (four != 0) break;
      }
      while (x < cols && l[x] == 0) ++x;
      if (x >= cols) break;
      const uint16_t id = l[x];
      int end = x + 1;
      while (end < cols && l[end] == id) ++end;
      auto [it, fresh] = bounds.try_emplace(id, Bounds{x, y, end - 1, y});
      if (!fresh) {
        Bounds& b = it->second;
        b.x0 = std::min(b.x0, x);
        b.x1 = std::max(b.x1, end - 1);
        b.y1 = y;  // rows come in order
      }
      x = end;
    }
  }
  std::map<int, cv::Rect> boxes;
  for (const auto& [id, b] : bounds) boxes.emplace(id, cv::Rect(b.x0, b.y0, b.x1 - b.x0 + 1, b.y1 - b.y0 + 1));
  return boxes;
}

}  // namespace anthesis::vision::internal
