#include "vision/guided_matching.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vision/internal/locator_common.h"

namespace anthesis::vision {

Status GuidedMatchOptions::Validate() const {
  auto bad = [](const std::string& m) -> Status { return MakeError(ErrorCode::kInvalidArgument, m); };
  if (!(std::isfinite(patch_scale) && patch_scale > 0.0)) return bad("guided match patch scale must be > 0");
  if (min_half_patch_px < 2 || max_half_patch_px < min_half_patch_px || max_half_patch_px > 200) {
    return bad("guided match patch half-size must satisfy 2 <= min <= max <= 200 px");
  }
  if (row_tolerance_px < 0 || row_tolerance_px > 50) return bad("guided match row tolerance must be in 0..50 px");
  if (!(min_score > 0.0 && min_score < 1.0)) return bad("guided match minimum score must be in (0, 1)");
  if (!(ambiguity_margin >= 0.0 && ambiguity_margin < 1.0)) return bad("guided match ambiguity margin must be in [0, 1)");
  if (!(min_patch_stddev >= 0.0)) return bad("guided match minimum patch contrast must be >= 0");
  return Status::Ok();
}

Expected<GuidedMatch> GuidedEpipolarMatch(const cv::Mat& reference, const cv::Mat& other, const Eigen::Vector2d& point_px,
                                          double radius_px, double min_disparity_px, double max_disparity_px,
                                          EpipolarDirection direction, const GuidedMatchOptions& o) {
  ANTHESIS_RETURN_IF_ERROR(o.Validate());
  if (reference.empty() || other.empty() || reference.size() != other.size() || reference.type() != other.type() ||
      (reference.type() != CV_8UC1 && reference.type() != CV_8UC3)) {
    return MakeError(ErrorCode::kInvalidArgument, "guided matching needs two 8-bit images of one size and type");
  }
  if (!point_px.allFinite() || !std::isfinite(radius_px) || radius_px < 0.0 || !std::isfinite(min_disparity_px) ||
      !std::isfinite(max_disparity_px) || min_disparity_px < 0.0 || max_disparity_px < min_disparity_px) {
    return MakeError(ErrorCode::kInvalidArgument, "guided matching needs a finite point, radius >= 0 and 0 <= min <= max disparity");
  }
  GuidedMatch out;
  const int width = reference.cols;
  const int height = reference.rows;
  const int cx = static_cast<int>(std::lround(point_px.x()));
  const int cy = static_cast<int>(std::lround(point_px.y()));
  // The whole patch must lie in the reference view: a feature cut by the image border (a
  // flower half out of view) has no reliable centre to match.
  const int half = std::clamp(static_cast<int>(std::lround(o.patch_scale * radius_px)), o.min_half_patch_px, o.max_half_patch_px);
  if (half > std::min({cx, cy, width - 1 - cx, height - 1 - cy})) {
    out.reason = "too near the image border to match by its patch";
    return out;
  }
  const cv::Mat patch = reference(cv::Rect(cx - half, cy - half, 2 * half + 1, 2 * half + 1));
  cv::Scalar mean;
  cv::Scalar stddev;
  cv::meanStdDev(patch, mean, stddev);
  double contrast = 0.0;
  for (int c = 0; c < patch.channels(); ++c) contrast = std::max(contrast, stddev[c]);
  if (contrast < o.min_patch_stddev) {
    out.reason = "its patch has too little texture to match";
    return out;
  }
  // Candidate patch centres in the other view: along the row band, over the disparity range.
  const double sign = direction == EpipolarDirection::kLeftToRight ? -1.0 : 1.0;
  const double x_near = cx + sign * min_disparity_px;
  const double x_far = cx + sign * max_disparity_px;
  const int x_first = std::max(half, static_cast<int>(std::ceil(std::min(x_near, x_far))));
  const int x_last = std::min(width - 1 - half, static_cast<int>(std::floor(std::max(x_near, x_far))));
  const int y_first = std::max(half, cy - o.row_tolerance_px);
  const int y_last = std::min(height - 1 - half, cy + o.row_tolerance_px);
  if (x_last - x_first < 2 || y_last < y_first) {
    out.reason = "its epipolar segment leaves the other view";
    return out;
  }
  cv::Mat scores;
  try {
    const cv::Mat strip = other(cv::Rect(x_first - half, y_first - half, x_last - x_first + 2 * half + 1,
                                         y_last - y_first + 2 * half + 1));
    // TM_CCOEFF_NORMED from exact integer sums (a fraction of OpenCV's DFT work for these
    // small patches and short bands; the same scores up to OpenCV's float rounding).
    internal::ZeroMeanNcc(strip, patch, scores);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("guided matching failed: ") + e.what());
  }
  // The best row per column: a profile along the line.
  const int columns = scores.cols;
  std::vector<float> profile(columns, -1.0f);
  std::vector<int> best_row(columns, 0);
  for (int r = 0; r < scores.rows; ++r) {
    const float* s = scores.ptr<float>(r);
    for (int c = 0; c < columns; ++c) {
      const float v = std::isfinite(s[c]) ? s[c] : -1.0f;
      if (v > profile[c]) {
        profile[c] = v;
        best_row[c] = r;
      }
    }
  }
  const int best = static_cast<int>(std::max_element(profile.begin(), profile.end()) - profile.begin());
  out.score = profile[best];
  // Other peaks: local maxima farther than the patch half-size from the best one.
  double second = -1.0;
  for (int c = 0; c < columns; ++c) {
    if (std::abs(c - best) <= half) continue;
    const bool peak = (c == 0 || profile[c] >= profile[c - 1]) && (c == columns - 1 || profile[c] >= profile[c + 1]);
    if (peak) second = std::max(second, static_cast<double>(profile[c]));
  }
  if (second > -1.0) out.second_score = second;
  char text[160];
  if (out.score < o.min_score) {
    std::snprintf(text, sizeof text, "no match along its epipolar line in the other view (best NCC %.2f < %.2f)", out.score,
                  o.min_score);
    out.reason = text;
    return out;
  }
  if (best == 0 || best == columns - 1) {
    out.reason = "its best match lies at the end of the disparity range";
    return out;
  }
  if (second >= o.min_score && second >= out.score - o.ambiguity_margin) {
    out.status = MatchStatus::kAmbiguous;
    std::snprintf(text, sizeof text, "several places on its epipolar line match (NCC %.2f and %.2f)", out.score, second);
    out.reason = text;
    return out;
  }
  // Subpixel: a parabola through the peak and its neighbours.
  const double left = profile[best - 1];
  const double centre = profile[best];
  const double right = profile[best + 1];
  const double denom = left - 2.0 * centre + right;
  const double offset = denom < 0.0 ? std::clamp(0.5 * (left - right) / denom, -0.5, 0.5) : 0.0;
  const double x_other = x_first + best + offset;
  out.status = MatchStatus::kMatched;
  out.other_px = Eigen::Vector2d(x_other, y_first + best_row[best]);
  out.disparity_px = direction == EpipolarDirection::kLeftToRight ? point_px.x() - x_other : x_other - point_px.x();
  // The patch was centred on the rounded point: carry its fraction over.
  out.disparity_px += direction == EpipolarDirection::kLeftToRight ? (cx - point_px.x()) : (point_px.x() - cx);
  out.other_px += point_px - Eigen::Vector2d(cx, cy);
  return out;
}

}  // namespace anthesis::vision
