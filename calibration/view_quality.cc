#include "calibration/view_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/calib3d.hpp>

#include "calibration/board_observation.h"
#include "calibration/mono_calibration.h"

namespace anthesis::calibration {

namespace {

std::string Fmt(double v, int decimals = 1) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

double MedianSpacing(const std::vector<cv::Point2f>& corners, const ChessboardSpec& board) {
  std::vector<double> s;
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      const size_t i = static_cast<size_t>(r * board.cols + c);
      if (c + 1 < board.cols) s.push_back(cv::norm(corners[i] - corners[i + 1]));
      if (r + 1 < board.rows) s.push_back(cv::norm(corners[i] - corners[i + static_cast<size_t>(board.cols)]));
    }
  }
  std::nth_element(s.begin(), s.begin() + static_cast<long>(s.size() / 2), s.end());
  return s[s.size() / 2];
}

}  // namespace

const char* ViewIssueName(ViewIssue issue) {
  switch (issue) {
    case ViewIssue::kTooBlurred: return "too_blurred";
    case ViewIssue::kLowContrast: return "low_contrast";
    case ViewIssue::kTooOblique: return "too_oblique";
    case ViewIssue::kTooSmall: return "too_small";
    case ViewIssue::kAtImageBorder: return "at_image_border";
  }
  return "unknown";
}

Status ViewQualityOptions::Validate() const {
  if (!(max_edge_width_px > 0) || !(min_contrast >= 0) || !(max_tilt_deg > 0 && max_tilt_deg <= 90) ||
      !(min_square_px >= 0) || !(min_border_clearance_squares >= 0) || !(focal_guess_px >= 0)) {
    return MakeError(ErrorCode::kInvalidArgument, "view quality limits must be positive (tilt at most 90 degrees)");
  }
  return Status::Ok();
}

std::string ViewQuality::Summary() const {
  if (problems.empty()) return "usable";
  std::string out;
  for (const ViewProblem& p : problems) out += (out.empty() ? "" : "; ") + p.message;
  return out;
}

Expected<ViewQuality> AssessView(const ChessboardDetection& detection, const ChessboardSpec& board,
                                 const ViewQualityOptions& options, const CameraModel* camera) {
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (!detection.found || static_cast<int>(detection.corners.size()) != board.CornerCount()) {
    return MakeError(ErrorCode::kInvalidArgument, "view quality needs a found board with all its corners");
  }
  ViewQuality q;
  const cv::Size size = detection.image_size;
  q.sharpness_px = detection.sharpness_px;
  q.contrast = detection.bright_level - detection.dark_level;
  q.square_px = MedianSpacing(detection.corners, board);
  q.border_clearance_px = 1e9;
  for (const cv::Point2f& p : detection.corners) {
    q.border_clearance_px = std::min({q.border_clearance_px, p.x + 0.5, p.y + 0.5, size.width - 0.5 - p.x,
                                      size.height - 0.5 - p.y});
  }

  // Board pose: exact under a known camera, else a distortion-free pinhole guess.
  const BoardObservation view = BoardObservation::FromCorners("", size, detection.corners, board);
  Rigid3 camera_from_board;
  bool posed = false;
  if (camera != nullptr && camera->width == size.width && camera->height == size.height) {
    auto pose = EstimateBoardPose(*camera, view);
    if (pose.ok()) {
      camera_from_board = *pose;
      posed = true;
    }
  }
  if (!posed) {
    const double f = options.focal_guess_px > 0 ? options.focal_guess_px : static_cast<double>(size.width);
    const cv::Matx33d k(f, 0, (size.width - 1) / 2.0, 0, f, (size.height - 1) / 2.0, 0, 0, 1);
    cv::Mat rvec;
    cv::Mat tvec;
    try {
      if (cv::solvePnP(board.BoardPointsCv(), detection.corners, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
        cv::Matx33d r;
        cv::Rodrigues(rvec, r);
        Eigen::Matrix3d re;
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) re(i, j) = r(i, j);
        }
        camera_from_board = Rigid3(re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
        posed = true;
      }
    } catch (const cv::Exception&) {
      posed = false;
    }
  }
  if (posed) {
    const Eigen::Vector3d centre_on_board((board.cols - 1) * 0.5 * board.square_mm, (board.rows - 1) * 0.5 * board.square_mm, 0);
    const Eigen::Vector3d centre = camera_from_board * centre_on_board;
    Eigen::Vector3d normal = camera_from_board.RotationMatrix().col(2);
    if (normal.dot(centre) > 0) normal = -normal;  // the side facing the camera
    q.tilt_deg = std::acos(std::min(1.0, std::abs(normal.dot(centre.normalized())))) * 180.0 / M_PI;
    q.tilt_x_deg = std::atan2(-normal.y(), -normal.z()) * 180.0 / M_PI;
    q.tilt_y_deg = std::atan2(normal.x(), -normal.z()) * 180.0 / M_PI;
    q.distance = centre.norm();
  }

  if (std::isfinite(q.sharpness_px) && q.sharpness_px > options.max_edge_width_px) {
    q.problems.push_back({ViewIssue::kTooBlurred, "too blurred (edge width " + Fmt(q.sharpness_px) + " px, limit " +
                                                      Fmt(options.max_edge_width_px) + "): hold still and focus"});
  }
  if (std::isfinite(q.contrast) && q.contrast < options.min_contrast) {
    q.problems.push_back({ViewIssue::kLowContrast, "low contrast (" + Fmt(q.contrast, 0) + " grey levels, limit " +
                                                       Fmt(options.min_contrast, 0) + "): add light"});
  }
  if (q.tilt_deg > options.max_tilt_deg) {
    q.problems.push_back({ViewIssue::kTooOblique, "too oblique (" + Fmt(q.tilt_deg, 0) + " degrees, limit " +
                                                      Fmt(options.max_tilt_deg, 0) + "): turn the board towards the camera"});
  }
  if (q.square_px < options.min_square_px) {
    q.problems.push_back({ViewIssue::kTooSmall, "too small (squares " + Fmt(q.square_px) + " px, limit " +
                                                    Fmt(options.min_square_px) + "): bring the board closer"});
  }
  const double needed = std::max(3.0, options.min_border_clearance_squares * q.square_px);
  if (q.border_clearance_px < needed) {
    q.problems.push_back({ViewIssue::kAtImageBorder, "board partly out of frame (a corner " + Fmt(q.border_clearance_px) +
                                                         " px from the edge, needs " + Fmt(needed) + ")"});
  }
  return q;
}

}  // namespace anthesis::calibration
