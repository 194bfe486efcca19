#include "vision/growth_axis.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include <opencv2/imgproc.hpp>


namespace anthesis::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Image pixels <-> the pistil-facing view: undistorted, rotated so A's ray is the optical
// axis, in pixels of focal length sqrt(fx fy), with A at the origin. Without a camera model it
// is the image itself, shifted so A is the origin.
class PistilView {
 public:
  PistilView(const calibration::CameraModel* camera, const cv::Point2d& pistil) : camera_(camera), pistil_(pistil) {
    if (camera_ == nullptr) return;
    f_ = std::sqrt(camera_->fx * camera_->fy);
    const Eigen::Vector2d n = camera_->Undistort({(pistil.x - camera_->cx) / camera_->fx,
                                                  (pistil.y - camera_->cy) / camera_->fy});
    // The rotation taking A's unit ray r onto +z (Rodrigues about r x z).
    const cv::Vec3d r = cv::normalize(cv::Vec3d(n.x(), n.y(), 1.0));
    const cv::Vec3d k = r.cross(cv::Vec3d(0.0, 0.0, 1.0));
    const double c = r[2];
    const cv::Matx33d kx(0.0, -k[2], k[1], k[2], 0.0, -k[0], -k[1], k[0], 0.0);
    rotation_ = cv::Matx33d::eye() + kx + kx * kx * (1.0 / (1.0 + c));
  }

  cv::Point2d Forward(const cv::Point2d& p) const {
    if (camera_ == nullptr) return p - pistil_;
    const Eigen::Vector2d n = camera_->Undistort({(p.x - camera_->cx) / camera_->fx, (p.y - camera_->cy) / camera_->fy});
    const cv::Vec3d r = rotation_ * cv::Vec3d(n.x(), n.y(), 1.0);
    return {f_ * r[0] / r[2], f_ * r[1] / r[2]};
  }

  cv::Point2d Backward(const cv::Point2d& v) const {
    if (camera_ == nullptr) return v + pistil_;
    const cv::Vec3d r = rotation_.t() * cv::Vec3d(v.x / f_, v.y / f_, 1.0);
    const Eigen::Vector2d d = camera_->Distort({r[0] / r[2], r[1] / r[2]});
    return {camera_->fx * d.x() + camera_->cx, camera_->fy * d.y() + camera_->cy};
  }

  // Image angle at A of the view's direction `deg`.
  double ImageAngleDeg(double deg) const {
    constexpr double kStep = 3.0;  // px: about a short growth arrow
    const double th = deg / kDeg;
    const cv::Point2d q = Backward({kStep * std::cos(th), kStep * std::sin(th)}) - Backward({0.0, 0.0});
    const double a = std::atan2(q.y, q.x) * kDeg;
    return a < 0.0 ? a + 360.0 : a;
  }

  // Camera-frame direction of a view-frame direction.
  cv::Vec3d ToCamera(const cv::Vec3d& v) const { return rotation_.t() * v; }

 private:
  const calibration::CameraModel* camera_;
  cv::Point2d pistil_;
  double f_ = 1.0;
  cv::Matx33d rotation_ = cv::Matx33d::eye();
};

struct Moments {
  double area = 0.0;
  cv::Point2d centroid;
  double cxx = 0.0, cxy = 0.0, cyy = 0.0;  // central second moments per unit area
};

// Area moments of a closed polygon (Green's theorem).
Moments PolygonMoments(const std::vector<cv::Point2d>& p) {
  double m00 = 0, m10 = 0, m01 = 0, m20 = 0, m11 = 0, m02 = 0;
  const size_t n = p.size();
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d& a = p[i];
    const cv::Point2d& b = p[(i + 1) % n];
    const double cross = a.x * b.y - b.x * a.y;
    m00 += cross;
    m10 += (a.x + b.x) * cross;
    m01 += (a.y + b.y) * cross;
    m20 += (a.x * a.x + a.x * b.x + b.x * b.x) * cross;
    m02 += (a.y * a.y + a.y * b.y + b.y * b.y) * cross;
    m11 += (a.x * b.y + 2.0 * a.x * a.y + 2.0 * b.x * b.y + b.x * a.y) * cross;
  }
  Moments m;
  m00 /= 2.0;
  if (std::abs(m00) < 1e-9) return m;
  m.area = std::abs(m00);
  m.centroid = {m10 / (6.0 * m00), m01 / (6.0 * m00)};
  m.cxx = m20 / (12.0 * m00) - m.centroid.x * m.centroid.x;
  m.cyy = m02 / (12.0 * m00) - m.centroid.y * m.centroid.y;
  m.cxy = m11 / (24.0 * m00) - m.centroid.x * m.centroid.y;
  return m;
}

// Asymmetry of an outline whose second moments are `m`: whitened (so an n-fold symmetric
// outline, n >= 5, becomes one with no harmonics below n except the mean radius), the 3rd and
// 4th harmonics of its radius about the centroid relative to the mean radius. A bite taken by
// a leaf, a fused neighbour or a folded petal shows up there.
double Asymmetry(const std::vector<cv::Point2d>& pts, const Moments& m) {
  // C^-1/2 by the eigen decomposition of the 2x2 covariance.
  const double tr = m.cxx + m.cyy;
  const double det = m.cxx * m.cyy - m.cxy * m.cxy;
  if (!(det > 0.0)) return 1.0;
  const double s = std::sqrt(det);
  const double t = std::sqrt(tr + 2.0 * s);
  // sqrt(C) = (C + s I) / t; its inverse, scaled by det^(1/4) to keep the size.
  const double scale = std::sqrt(s);
  const double ia = (m.cyy + s) / (s * t) * scale;
  const double ib = -m.cxy / (s * t) * scale;
  const double id = (m.cxx + s) / (s * t) * scale;
  std::complex<double> c3(0.0), c4(0.0);
  double c0 = 0.0;
  double total = 0.0;
  const size_t n = pts.size();
  std::vector<double> rad(n), ang(n);
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d d = pts[i] - m.centroid;
    const double x = ia * d.x + ib * d.y;
    const double y = ib * d.x + id * d.y;
    rad[i] = std::hypot(x, y);
    ang[i] = std::atan2(y, x);
  }
  for (size_t i = 0; i < n; ++i) {
    // Weight each point by half the angle to its neighbours (uneven point spacing).
    const double w = 0.5 * std::abs(std::remainder(ang[(i + 1) % n] - ang[(i + n - 1) % n], 2.0 * kPi));
    c0 += w * rad[i];
    c3 += w * rad[i] * std::polar(1.0, -3.0 * ang[i]);
    c4 += w * rad[i] * std::polar(1.0, -4.0 * ang[i]);
    total += w;
  }
  if (!(total > 0.0) || !(c0 > 0.0)) return 1.0;
  return std::sqrt(std::norm(c3) + std::norm(c4)) / c0;
}

double Wrap360(double deg) {
  const double d = std::fmod(deg, 360.0);
  return d < 0.0 ? d + 360.0 : d;
}

double SignedDiffDeg(double a, double b) { return std::remainder(a - b, 360.0); }

// Mean capped loss of one hypothesis of the anchored outline model (see AnchoredOutlineOptions),
// with R refined twice from the points within the cap (R starts at `radius`, is updated in place).
struct AnchoredPoints {
  std::vector<double> dx, dy, w;  // offsets from the anchor, vertex weights
  double total = 0.0;             // sum of w
};

// The trigonometry of one hypothesis (direction psi, tilt theta, ring offset c), computed once
// per grid point: the coarse grid shares each direction's and each tilt's sines and cosines.
struct AnchoredPose {
  double ce = 1.0, se = 0.0;  // cos, sin of the direction
  double inv_ct = 1.0;        // 1 / cos(tilt)
  double shift = 0.0;         // c sin(tilt): the ring centre's offset from A along the axis, share of R
};

AnchoredPose MakePose(double psi, double theta, double c) {
  return {std::cos(psi), std::sin(psi), 1.0 / std::cos(theta), c * std::sin(theta)};
}

// `bound`: the caller keeps the hypothesis only if its cost is below this, so the final pass
// stops (returns infinity) once its partial sum, which only grows, reaches bound x total (with
// a 1e-12 margin for the rounding of that product). The sum runs in the same order either way,
// so a hypothesis that is kept has the same cost as without the bound.
double AnchoredCost(const AnchoredPoints& p, const AnchoredPose& pose, double cap, double* radius,
                    double* inlier_weight, double bound = std::numeric_limits<double>::infinity()) {
  const double cap2 = cap * cap;
  const double stop = bound * p.total * (1.0 + 1e-12);
  const size_t n = p.w.size();
  double cost = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    const double r0 = *radius;
    const double inv_r0 = 1.0 / r0;
    const double offset = pose.shift * r0;
    double in_w = 0.0;
    double in_wr = 0.0;
    cost = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const double along = (p.dx[i] * pose.ce + p.dy[i] * pose.se - offset) * pose.inv_ct;
      const double across = p.dy[i] * pose.ce - p.dx[i] * pose.se;
      const double r = std::sqrt(along * along + across * across);
      const double e = r * inv_r0 - 1.0;
      if (std::abs(e) < cap) {
        in_w += p.w[i];
        in_wr += p.w[i] * r;
        cost += p.w[i] * e * e;
      } else {
        cost += p.w[i] * cap2;
      }
      // Checked every 8 points of the final pass (the check costs about as much as a point).
      if (pass == 1 && (i & 7) == 7 && cost >= stop) return std::numeric_limits<double>::infinity();
    }
    if (inlier_weight != nullptr) *inlier_weight = in_w;
    if (in_w > 0.0) *radius = in_wr / in_w;
  }
  const double mean = cost / p.total;
  return mean < bound ? mean : std::numeric_limits<double>::infinity();
}

struct AnchoredHypothesis {
  double psi = 0.0, theta = 0.0, c = 0.0, radius = 0.0, cost = std::numeric_limits<double>::infinity();
};

// Pattern search about `h`: a 3 x 3 x 3 grid of direction, tilt and offset steps, moved to its
// best point, the steps halved each round (until the direction step is below fine_step).
AnchoredHypothesis RefineAnchored(const AnchoredPoints& p, AnchoredHypothesis h, double step, double c_step,
                                  double fine_step, const AnchoredOutlineOptions& o) {
  const double max_theta = o.max_tilt_deg / kDeg;
  for (int round = 0; round < 12 && step > 0.99 * fine_step; ++round) {
    AnchoredHypothesis best = h;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        for (int k = -1; k <= 1; ++k) {
          if (i == 0 && j == 0 && k == 0) continue;
          AnchoredHypothesis q = h;
          q.psi = h.psi + i * step;
          q.theta = std::clamp(h.theta + j * step, 0.0, max_theta);
          q.c = std::clamp(h.c + k * c_step, 0.0, o.max_centre_offset);
          q.cost = AnchoredCost(p, MakePose(q.psi, q.theta, q.c), o.residual_cap, &q.radius, nullptr, best.cost);
          if (q.cost < best.cost) best = q;
        }
      }
    }
    h = best;
    step *= 0.5;
    c_step *= 0.5;
  }
  return h;
}

}  // namespace

Status AnchoredOutlineOptions::Validate() const {
  const bool ok = std::isfinite(residual_cap) && residual_cap > 0.0 && residual_cap <= 1.0 &&
                  std::isfinite(max_tilt_deg) && max_tilt_deg > 0.0 && max_tilt_deg <= 85.0 &&
                  std::isfinite(max_centre_offset) && max_centre_offset >= 0.0 && max_centre_offset <= 2.0 &&
                  std::isfinite(coarse_step_deg) && coarse_step_deg >= 0.5 && coarse_step_deg <= 45.0 &&
                  std::isfinite(fine_step_deg) && fine_step_deg >= 0.01 && fine_step_deg <= coarse_step_deg &&
                  std::isfinite(max_vertex_weight_px) && max_vertex_weight_px > 0.0;
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "anchored outline options out of range (cap 0..1, tilt 0..85 deg, offset 0..2, step 0.5..45 deg, "
                     "fine step 0.01 deg..step, positive vertex weight)");
  }
  return Status::Ok();
}

AnchoredOutline FitAnchoredOutline(const std::vector<cv::Point2d>& outline, const cv::Point2d& anchor,
                                   const AnchoredOutlineOptions& options) {
  AnchoredOutline out;
  const size_t n = outline.size();
  if (n < 5) return out;
  AnchoredPoints p;
  p.dx.resize(n);
  p.dy.resize(n);
  p.w.resize(n);
  double mean_r = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d& q = outline[i];
    const double l0 = cv::norm(q - outline[(i + n - 1) % n]);
    const double l1 = cv::norm(outline[(i + 1) % n] - q);
    p.dx[i] = q.x - anchor.x;
    p.dy[i] = q.y - anchor.y;
    p.w[i] = std::min(options.max_vertex_weight_px, 0.5 * (l0 + l1));
    p.total += p.w[i];
    mean_r += p.w[i] * std::hypot(p.dx[i], p.dy[i]);
  }
  if (!(p.total > 0.0) || !(mean_r > 0.0) || !std::isfinite(mean_r)) return out;
  mean_r /= p.total;

  // Coarse search: every direction, tilts from 0, two ring offsets. Only the best hypothesis of
  // each direction can be the best or the opposite side's best, so a hypothesis stops as soon
  // as it cannot beat its direction's best so far.
  const double step = options.coarse_step_deg / kDeg;
  const int n_psi = std::max(4, static_cast<int>(std::lround(360.0 / options.coarse_step_deg)));
  const int n_theta = static_cast<int>(std::floor(options.max_tilt_deg / options.coarse_step_deg)) + 1;
  const double offsets[2] = {0.25 * options.max_centre_offset, 0.75 * options.max_centre_offset};
  std::vector<double> cos_t(n_theta), sin_t(n_theta);
  for (int j = 0; j < n_theta; ++j) {
    cos_t[j] = std::cos(j * step);
    sin_t[j] = std::sin(j * step);
  }
  std::vector<AnchoredHypothesis> per_direction(static_cast<size_t>(n_psi));  // each direction's best
  AnchoredHypothesis best;
  for (int i = 0; i < n_psi; ++i) {
    const double psi = 2.0 * kPi * i / n_psi;
    AnchoredPose pose;
    pose.ce = std::cos(psi);
    pose.se = std::sin(psi);
    AnchoredHypothesis& dir_best = per_direction[static_cast<size_t>(i)];
    for (int j = 0; j < n_theta; ++j) {
      pose.inv_ct = 1.0 / cos_t[j];
      for (double c : offsets) {
        AnchoredHypothesis h;
        h.psi = psi;
        h.theta = j * step;
        h.c = c;
        h.radius = mean_r;
        pose.shift = c * sin_t[j];
        h.cost = AnchoredCost(p, pose, options.residual_cap, &h.radius, nullptr, dir_best.cost);
        if (h.cost < dir_best.cost) dir_best = h;
      }
    }
    if (dir_best.cost < best.cost) best = dir_best;
  }
  if (!std::isfinite(best.cost)) return out;
  // The best hypothesis on the other side of the axis (direction more than 90 deg away).
  AnchoredHypothesis opposite;
  for (const auto& h : per_direction) {
    if (std::abs(std::remainder(h.psi - best.psi, 2.0 * kPi)) > 0.5 * kPi && h.cost < opposite.cost) opposite = h;
  }
  const double c_step = 0.25 * options.max_centre_offset;
  // Refined from half the coarse step down to the fine step.
  const double fine_step = options.fine_step_deg / kDeg;
  best = RefineAnchored(p, best, 0.5 * step, c_step, fine_step, options);
  if (std::isfinite(opposite.cost)) opposite = RefineAnchored(p, opposite, 0.5 * step, c_step, fine_step, options);
  double inlier_weight = 0.0;
  double radius = best.radius;
  AnchoredCost(p, MakePose(best.psi, best.theta, best.c), options.residual_cap, &radius, &inlier_weight);
  out.valid = true;
  out.direction_deg = Wrap360(best.psi * kDeg);
  out.tilt_deg = best.theta * kDeg;
  out.radius_px = best.radius;
  out.centre_offset = best.c;
  out.cost = best.cost;
  out.opposite_cost = std::isfinite(opposite.cost) ? opposite.cost : best.cost;
  out.inlier_share = inlier_weight / p.total;
  return out;
}

Status GrowthAxisOptions::Validate() const {
  const bool ok = std::isfinite(edge_offset_px) && edge_offset_px >= 0.0 && edge_offset_px <= 2.0 &&
                  std::isfinite(axis_noise) && axis_noise > 0.0 && std::isfinite(asymmetry_gain) &&
                  asymmetry_gain >= 0.0 && std::isfinite(keypoint_sigma_px) && keypoint_sigma_px > 0.0 &&
                  std::isfinite(sign_sigma_px) && sign_sigma_px > 0.0 && !std::isnan(anchored_above_asymmetry) &&
                  anchored_above_asymmetry >= 0.0 && std::isfinite(anchored_sigma_deg) && anchored_sigma_deg > 0.0 &&
                  std::isfinite(anchored_max_cost) && anchored_max_cost > 0.0 && std::isfinite(anchored_min_side_margin);
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "growth axis options out of range (edge offset 0..2 px, positive noise and sigmas, gain >= 0, "
                     "anchored asymmetry >= 0 or infinity)");
  }
  return anchored.Validate();
}

GrowthAxis EstimateGrowthAxis(const std::vector<cv::Point>& contour, const cv::Point2d& pistil,
                              const cv::Point2d& arrow_end, const calibration::CameraModel* camera,
                              const GrowthAxisOptions& options) {
  GrowthAxis out;
  out.orientation_deg = kNaN;
  if (contour.size() < 5 || !std::isfinite(pistil.x) || !std::isfinite(pistil.y)) return out;
  const PistilView view(camera, pistil);
  out.perspective = camera != nullptr;

  // The outline: the contour itself, or its convex hull, which bridges the notches between
  // petals (whose depth varies with each petal's width) and bites taken by occluders.
  std::vector<cv::Point> hull;
  if (options.convex_hull) cv::convexHull(contour, hull);
  const std::vector<cv::Point>& source = options.convex_hull ? hull : contour;
  if (source.size() < 3) return out;
  std::vector<cv::Point2d> outline(source.begin(), source.end());
  for (auto& p : outline) p = view.Forward(p);
  const Moments m = PolygonMoments(outline);
  if (!(m.area > 0.0)) return out;
  const double half_sum = 0.5 * (m.cxx + m.cyy);
  const double root = std::hypot(0.5 * (m.cxx - m.cyy), m.cxy);
  const double major = half_sum + root;
  const double minor = std::max(0.0, half_sum - root);
  if (!(major > 0.0)) return out;
  out.valid = true;
  // Contour points are pixel centres, ~edge_offset_px inside the outline: for an ellipse of
  // semi-axes a = 2 sqrt(major), b = 2 sqrt(minor) that shrinks both by the offset.
  out.axis_ratio = std::clamp((2.0 * std::sqrt(minor) + options.edge_offset_px) /
                                  (2.0 * std::sqrt(major) + options.edge_offset_px),
                              0.0, 1.0);
  out.tilt_deg = std::acos(std::clamp(out.axis_ratio, 0.0, 1.0)) * kDeg;
  out.asymmetry = Asymmetry(outline, m);
  // Minor axis angle in the view, and where the centroid lies along it (the petal ring lies
  // beyond A along the growth axis, so the centroid's side is the growth side).
  const double minor_deg = 0.5 * std::atan2(2.0 * m.cxy, m.cxx - m.cyy) * kDeg + 90.0;
  const cv::Point2d minor_dir(std::cos(minor_deg / kDeg), std::sin(minor_deg / kDeg));
  const double offset = m.centroid.dot(minor_dir);
  out.centroid_offset_px = std::abs(offset);
  const double centroid_side_deg = Wrap360(offset < 0.0 ? minor_deg + 180.0 : minor_deg);
  out.axis_side_deg = view.ImageAngleDeg(centroid_side_deg);
  const double elongation = 1.0 - minor / major;
  const double axis_sigma =
      elongation > 0.0 ? options.axis_noise * (1.0 + options.asymmetry_gain * out.asymmetry) / elongation : kPi;
  out.axis_sigma_deg = std::min(180.0, axis_sigma * kDeg);

  // The arrow A -> B in the view.
  double arrow_deg = kNaN;
  double arrow_sigma_deg = 180.0;
  double arrow_along = 0.0;  // B's offset from A along the minor axis, px
  if (std::isfinite(arrow_end.x) && std::isfinite(arrow_end.y) && arrow_end != pistil) {
    const cv::Point2d b = view.Forward(arrow_end);
    const double len = std::hypot(b.x, b.y);
    if (len > 0.0) {
      arrow_deg = Wrap360(std::atan2(b.y, b.x) * kDeg);
      arrow_sigma_deg = std::min(180.0, options.keypoint_sigma_px / len * kDeg);
      arrow_along = b.dot(minor_dir);
    }
  }

  // The side: the centroid's and B's offsets along the axis both measure the ring centre's
  // offset from A; combined by their expected errors.
  const double ws = 1.0 / (options.sign_sigma_px * options.sign_sigma_px);
  const double wk = std::isfinite(arrow_deg) ? 1.0 / (options.keypoint_sigma_px * options.keypoint_sigma_px) : 0.0;
  const double along = (ws * offset + wk * arrow_along) / (ws + wk);
  const double along_sigma = 1.0 / std::sqrt(ws + wk);
  out.sign_confidence = 0.5 * std::erfc(-std::abs(along) / (along_sigma * std::sqrt(2.0)));
  double dir_deg = Wrap360(along < 0.0 ? minor_deg + 180.0 : minor_deg);
  double sigma_deg = out.axis_sigma_deg;
  out.source = "axis";
  // The direction: the signed axis and the arrow, weighted by their expected errors; when
  // they disagree by more than 3 combined sigmas, the sharper one alone.
  if (std::isfinite(arrow_deg)) {
    const double d = SignedDiffDeg(dir_deg, arrow_deg);
    const double combined = std::hypot(sigma_deg, arrow_sigma_deg);
    if (std::abs(d) > 3.0 * combined) {
      if (arrow_sigma_deg < sigma_deg) {
        dir_deg = arrow_deg;
        sigma_deg = arrow_sigma_deg;
        out.source = "arrow";
      }
    } else {
      const double wa = 1.0 / (arrow_sigma_deg * arrow_sigma_deg);
      const double wx = 1.0 / (sigma_deg * sigma_deg);
      dir_deg = Wrap360(arrow_deg + d * wx / (wa + wx));
      sigma_deg = 1.0 / std::sqrt(wa + wx);
      out.source = wx < 0.1 * wa ? "arrow" : (wa < 0.1 * wx ? "axis" : "fused");
    }
  }
  // A bitten or merged outline: the anchored outline model's direction (and tilt) instead.
  out.anchored_deg = kNaN;
  if (out.asymmetry > options.anchored_above_asymmetry) {
    out.anchored = FitAnchoredOutline(outline, cv::Point2d(0.0, 0.0), options.anchored);
    if (out.anchored.valid) out.anchored_deg = view.ImageAngleDeg(out.anchored.direction_deg);
    if (out.anchored.valid && out.anchored.cost < options.anchored_max_cost &&
        out.anchored.opposite_cost - out.anchored.cost > options.anchored_min_side_margin) {
      dir_deg = out.anchored.direction_deg;
      sigma_deg = options.anchored_sigma_deg;
      out.source = "anchored";
      if (options.anchored_tilt) {
        out.tilt_deg = out.anchored.tilt_deg;
        out.axis_ratio = std::cos(out.anchored.tilt_deg / kDeg);
      }
    }
  }
  out.orientation_deg = view.ImageAngleDeg(dir_deg);
  out.sigma_deg = sigma_deg;
  out.axis_deg = std::fmod(view.ImageAngleDeg(Wrap360(minor_deg)), 180.0);
  if (camera != nullptr) {
    const double theta = out.tilt_deg / kDeg;
    const double psi = dir_deg / kDeg;
    // The axis points from A to the ring centre; at tilt 0 it points at the camera (-z).
    out.axis_in_camera = view.ToCamera(
        cv::Vec3d(std::sin(theta) * std::cos(psi), std::sin(theta) * std::sin(psi), -std::cos(theta)));
  }
  return out;
}

}  // namespace anthesis::vision
