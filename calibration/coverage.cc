#include "calibration/coverage.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace anthesis::calibration {

namespace {

double Cross(const cv::Point2f& a, const cv::Point2f& b) { return static_cast<double>(a.x) * b.y - static_cast<double>(a.y) * b.x; }

const char* RegionName(int col, int row) {
  static const char* kNames[3][3] = {{"top left", "top", "top right"},
                                     {"left", "centre", "right"},
                                     {"bottom left", "bottom", "bottom right"}};
  return kNames[row][col];
}

}  // namespace

ViewMetrics ComputeViewMetrics(const std::vector<cv::Point2f>& corners, const ChessboardSpec& board,
                               cv::Size image_size, const ViewQuality& quality) {
  ViewMetrics m;
  if (static_cast<int>(corners.size()) != board.CornerCount() || image_size.area() <= 0) return m;
  const cv::Point2f up_left = corners.front();
  const cv::Point2f up_right = corners[static_cast<size_t>(board.cols - 1)];
  const cv::Point2f down_right = corners.back();
  const cv::Point2f down_left = corners[static_cast<size_t>((board.rows - 1) * board.cols)];
  // Shoelace area of the outer-corner quadrilateral.
  const double area = 0.5 * std::abs(Cross(up_left, up_right) + Cross(up_right, down_right) +
                                     Cross(down_right, down_left) + Cross(down_left, up_left));
  const double border = std::sqrt(area);
  cv::Point2d mean(0, 0);
  for (const cv::Point2f& p : corners) mean += cv::Point2d(p.x, p.y);
  mean *= 1.0 / static_cast<double>(corners.size());
  m.x = std::clamp((mean.x - border / 2) / std::max(1.0, image_size.width - border), 0.0, 1.0);
  m.y = std::clamp((mean.y - border / 2) / std::max(1.0, image_size.height - border), 0.0, 1.0);
  m.size = std::sqrt(area / image_size.area());
  const cv::Point2d a = up_left - up_right;
  const cv::Point2d b = down_right - up_right;
  const double angle = std::acos(std::clamp(a.dot(b) / (cv::norm(a) * cv::norm(b) + 1e-12), -1.0, 1.0));
  m.skew = std::min(1.0, 2.0 * std::abs(M_PI / 2 - angle));
  m.tilt_x_deg = quality.tilt_x_deg;
  m.tilt_y_deg = quality.tilt_y_deg;
  return m;
}

Status CoverageOptions::Validate() const {
  if (heat_cols < 1 || heat_rows < 1 || heat_cols > 200 || heat_rows > 200) {
    return MakeError(ErrorCode::kInvalidArgument, "heat map must have 1..200 cells per side");
  }
  if (!(min_view_distance >= 0) || !(x_range > 0) || !(y_range > 0) || !(size_range > 0) || !(skew_range > 0) ||
      !(tilt_goal_deg >= 0) || recommended_views < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "coverage ranges must be positive");
  }
  return Status::Ok();
}

CoverageTracker::CoverageTracker(cv::Size image_size, CoverageOptions options)
    : image_size_(image_size), options_(options) {
  Clear();
}

void CoverageTracker::Clear() {
  metrics_.clear();
  heat_ = cv::Mat::zeros(std::max(1, options_.heat_rows), std::max(1, options_.heat_cols), CV_32F);
}

void CoverageTracker::Add(const ViewMetrics& metrics, const std::vector<cv::Point2f>& corners) {
  metrics_.push_back(metrics);
  for (const cv::Point2f& p : corners) {
    const int c = std::clamp(static_cast<int>((p.x + 0.5) / image_size_.width * heat_.cols), 0, heat_.cols - 1);
    const int r = std::clamp(static_cast<int>((p.y + 0.5) / image_size_.height * heat_.rows), 0, heat_.rows - 1);
    heat_.at<float>(r, c) += 1.0f;
  }
}

double CoverageTracker::DistanceToNearest(const ViewMetrics& m) const {
  double best = std::numeric_limits<double>::infinity();
  for (const ViewMetrics& h : metrics_) {
    const double d = std::abs(m.x - h.x) + std::abs(m.y - h.y) + std::abs(m.size - h.size) + std::abs(m.skew - h.skew) +
                     (std::abs(m.tilt_x_deg - h.tilt_x_deg) + std::abs(m.tilt_y_deg - h.tilt_y_deg)) / 90.0;
    best = std::min(best, d);
  }
  return best;
}

std::vector<CoverageBar> CoverageTracker::Bars() const {
  struct Spec {
    const char* name;
    double ViewMetrics::*field;
    double range;
  };
  const Spec specs[] = {{"X", &ViewMetrics::x, options_.x_range},
                        {"Y", &ViewMetrics::y, options_.y_range},
                        {"Size", &ViewMetrics::size, options_.size_range},
                        {"Skew", &ViewMetrics::skew, options_.skew_range}};
  std::vector<CoverageBar> bars;
  for (const Spec& s : specs) {
    CoverageBar bar;
    bar.name = s.name;
    if (!metrics_.empty()) {
      bar.min = bar.max = metrics_.front().*s.field;
      for (const ViewMetrics& m : metrics_) {
        bar.min = std::min(bar.min, m.*s.field);
        bar.max = std::max(bar.max, m.*s.field);
      }
      // ROS fills Size and Skew from zero as well: a board held close (large) or tilted
      // (skewed) once is progress even without a small or square one.
      const double low = (s.field == &ViewMetrics::x || s.field == &ViewMetrics::y) ? bar.min : 0.0;
      bar.progress = std::min(1.0, (bar.max - low) / s.range);
    }
    bars.push_back(bar);
  }
  return bars;
}

double CoverageTracker::CoveredFraction() const {
  return static_cast<double>(cv::countNonZero(heat_)) / static_cast<double>(heat_.total());
}

PoseHint CoverageTracker::NextPose() const {
  PoseHint hint;
  if (metrics_.empty()) {
    hint.kind = PoseHint::Kind::kShowBoard;
    hint.text = "Hold the board in front of the camera with all of it in view";
    return hint;
  }
  // 1. Image regions (3 x 3): the least covered one, if it is poorly covered.
  double worst = 2.0;
  int worst_col = 1;
  int worst_row = 1;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      const cv::Rect cells(col * heat_.cols / 3, row * heat_.rows / 3,
                           std::max(1, (col + 1) * heat_.cols / 3 - col * heat_.cols / 3),
                           std::max(1, (row + 1) * heat_.rows / 3 - row * heat_.rows / 3));
      const double fraction = static_cast<double>(cv::countNonZero(heat_(cells))) / cells.area();
      if (fraction < worst) {
        worst = fraction;
        worst_col = col;
        worst_row = row;
      }
    }
  }
  if (worst < 0.5) {
    hint.kind = PoseHint::Kind::kMoveToRegion;
    hint.region = cv::Rect2d(worst_col / 3.0, worst_row / 3.0, 1.0 / 3.0, 1.0 / 3.0);
    hint.text = std::string("Move the board to the ") + RegionName(worst_col, worst_row) + " of the image";
    return hint;
  }
  // 2. Distance.
  const std::vector<CoverageBar> bars = Bars();
  const CoverageBar& size_bar = bars[2];
  if (size_bar.max < 0.5) {
    hint.kind = PoseHint::Kind::kCloser;
    hint.text = "Bring the board closer so it fills half of the image";
    return hint;
  }
  if (size_bar.max - size_bar.min < 0.5 * options_.size_range) {
    hint.kind = PoseHint::Kind::kFarther;
    hint.text = "Move the board farther away";
    return hint;
  }
  // 3. Tilt, each of the four directions.
  double max_x = -90;
  double min_x = 90;
  double max_y = -90;
  double min_y = 90;
  for (const ViewMetrics& m : metrics_) {
    max_x = std::max(max_x, m.tilt_x_deg);
    min_x = std::min(min_x, m.tilt_x_deg);
    max_y = std::max(max_y, m.tilt_y_deg);
    min_y = std::min(min_y, m.tilt_y_deg);
  }
  const double goal = options_.tilt_goal_deg;
  const auto tilt = [&](double tx, double ty, const char* text) {
    hint.kind = PoseHint::Kind::kTilt;
    hint.tilt_x_deg = tx;
    hint.tilt_y_deg = ty;
    hint.text = text;
    return hint;
  };
  if (max_x < goal) return tilt(goal, 0, "Tilt the board so its top edge is farther from the camera");
  if (min_x > -goal) return tilt(-goal, 0, "Tilt the board so its bottom edge is farther from the camera");
  if (max_y < goal) return tilt(0, goal, "Turn the board so its right edge is farther from the camera");
  if (min_y > -goal) return tilt(0, -goal, "Turn the board so its left edge is farther from the camera");
  // 4. Count.
  if (size() < options_.recommended_views) {
    hint.kind = PoseHint::Kind::kMoreViews;
    hint.text = std::to_string(options_.recommended_views - size()) +
                " more views from new positions and tilts, especially near the image corners";
    return hint;
  }
  hint.kind = PoseHint::Kind::kEnough;
  hint.text = "Coverage is complete: calibrate (more varied views still lower the uncertainty)";
  return hint;
}

}  // namespace anthesis::calibration
