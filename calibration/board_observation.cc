#include "calibration/board_observation.h"

#include <cmath>

namespace anthesis::calibration {

Status BoardObservation::Validate() const {
  const std::string who = name.empty() ? std::string("a view") : "view '" + name + "'";
  if (image_size.width <= 0 || image_size.height <= 0) {
    return MakeError(ErrorCode::kInvalidArgument, who + " has no image size");
  }
  if (corners_px.size() != board_points.size()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     who + " has " + std::to_string(corners_px.size()) + " corners but " +
                         std::to_string(board_points.size()) + " board points");
  }
  if (corners_px.size() < 4) {
    return MakeError(ErrorCode::kInvalidArgument, who + " has fewer than 4 corners");
  }
  for (size_t i = 0; i < corners_px.size(); ++i) {
    if (!corners_px[i].allFinite() || !board_points[i].allFinite()) {
      return MakeError(ErrorCode::kInvalidArgument, who + " has a non-finite corner or board point");
    }
  }
  return Status::Ok();
}

BoardObservation BoardObservation::FromCorners(std::string name, cv::Size image_size,
                                               const std::vector<cv::Point2f>& corners,
                                               const ChessboardSpec& board) {
  BoardObservation view;
  view.name = std::move(name);
  view.image_size = image_size;
  view.board_points = board.BoardPoints();
  view.corners_px.reserve(corners.size());
  for (const cv::Point2f& p : corners) view.corners_px.emplace_back(p.x, p.y);
  return view;
}

std::vector<cv::Point2f> CornersCv(const BoardObservation& view) {
  std::vector<cv::Point2f> out;
  out.reserve(view.corners_px.size());
  for (const Eigen::Vector2d& p : view.corners_px) {
    out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return out;
}

std::vector<cv::Point3f> BoardPointsCv(const BoardObservation& view) {
  std::vector<cv::Point3f> out;
  out.reserve(view.board_points.size());
  for (const Eigen::Vector3d& p : view.board_points) {
    out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  return out;
}

}  // namespace anthesis::calibration
