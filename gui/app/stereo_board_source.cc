#include "gui/app/stereo_board_source.h"

#include <algorithm>
#include <cstdio>

#include <opencv2/core.hpp>

#include "gui/app/rig_geometry.h"
#include "robot/sim/chessboard_scene.h"

namespace anthesis::gui {

namespace {

constexpr int kWantedPoses = 32;
constexpr int kPoseAttempts = 400;
constexpr double kMarginPx = 12.0;

// Every inner corner of `board` in front of the camera and `margin` pixels inside its image.
bool SeesWholeBoard(const calibration::CameraModel& camera, const Rigid3& camera_from_world,
                    const robot::sim::ChessboardTarget& board, double margin) {
  for (const Eigen::Vector3d& corner : board.CornersInWorld()) {
    const Eigen::Vector3d p = camera_from_world * corner;
    if (p.z() <= 1.0) return false;
    const Eigen::Vector2d px = camera.Project(p);
    if (!(px.x() >= margin && px.y() >= margin && px.x() <= camera.width - 1 - margin &&
          px.y() <= camera.height - 1 - margin)) {
      return false;
    }
  }
  return true;
}

}  // namespace

Expected<std::pair<std::string, std::string>> ParseStereoCameraNames(const std::string& text) {
  if (text.empty()) return std::pair<std::string, std::string>{};
  const size_t comma = text.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 >= text.size() || text.find(',', comma + 1) != std::string::npos) {
    return MakeError(ErrorCode::kInvalidArgument, "stereoboard:LEFT,RIGHT names two cameras, got '" + text + "'");
  }
  return std::pair<std::string, std::string>{text.substr(0, comma), text.substr(comma + 1)};
}

Expected<std::unique_ptr<StereoBoardSource>> StereoBoardSource::Create(const robot::RigProfile& profile,
                                                                       const StereoBoardRequest& request) {
  std::string left_name = request.left;
  std::string right_name = request.right;
  if (left_name.empty() || right_name.empty()) {
    if (!profile.stereo) {
      return MakeError(ErrorCode::kFailedPrecondition,
                       "the rig '" + profile.name + "' has no stereo pair: name two cameras (stereoboard:LEFT,RIGHT)");
    }
    left_name = profile.stereo->left;
    right_name = profile.stereo->right;
  }
  if (left_name == right_name) return MakeError(ErrorCode::kInvalidArgument, "a stereo pair needs two different cameras");
  const robot::CameraProfile* left = profile.FindCamera(left_name);
  const robot::CameraProfile* right = profile.FindCamera(right_name);
  if (left == nullptr || right == nullptr) {
    return MakeError(ErrorCode::kNotFound, "the rig has no camera '" + (left == nullptr ? left_name : right_name) + "'");
  }
  if (left->mount != right->mount) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "'" + left_name + "' and '" + right_name + "' are mounted on different parts: not a rigid stereo pair");
  }
  if (left->width != right->width || left->height != right->height) {
    return MakeError(ErrorCode::kFailedPrecondition, "the stereo cameras differ in image size");
  }
  const calibration::CameraModel left_model = ProfileCameraModel(*left);
  const calibration::CameraModel right_model = ProfileCameraModel(*right);
  // Both on the same part: their relative pose does not depend on the gantry's position.
  const Rigid3 right_from_left = GantryFromCamera(*right, {}).Inverse() * GantryFromCamera(*left, {});

  robot::sim::ChessboardSceneOptions scene;
  scene.inner_cols = request.board_cols;
  scene.inner_rows = request.board_rows;
  scene.square_mm = request.board_square_mm;
  auto world = robot::sim::MakeChessboardWorld(scene, request.seed);
  if (!world.ok()) return world.error();
  if (!world->chessboard) return MakeError(ErrorCode::kInternal, "the chessboard scene has no board");

  // Poses drawn for the left camera (varied distance, tilt, roll, place in the image), kept
  // when the right camera sees the whole board too.
  robot::sim::ChessboardPoseOptions pose_options;
  pose_options.max_fill = 0.7;  // room for the other camera's shifted view
  std::vector<Rigid3> poses;
  for (int i = 0; i < kPoseAttempts && static_cast<int>(poses.size()) < kWantedPoses; ++i) {
    auto pose = robot::sim::SampleChessboardCameraPose(left_model, *world->chessboard, pose_options,
                                                       request.seed * 7919 + static_cast<uint64_t>(i));
    if (!pose.ok()) continue;
    if (SeesWholeBoard(right_model, right_from_left * *pose, *world->chessboard, kMarginPx)) poses.push_back(*pose);
  }
  if (poses.size() < 3) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "the cameras '" + left_name + "' and '" + right_name + "' cannot both see the whole board");
  }

  robot::SimulatedCameraOptions left_options;
  left_options.fps = request.fps;
  left_options.render.threads = 1;  // the other core draws the UI
  robot::SimulatedCameraOptions right_options = left_options;
  right_options.fps = 0.0;  // paced by the left camera
  auto left_source = robot::SimulatedCameraSource::Create(*world, left_model, poses.front(), left_options);
  if (!left_source.ok()) return left_source.error();
  auto right_source = robot::SimulatedCameraSource::Create(*world, right_model, right_from_left * poses.front(), right_options);
  if (!right_source.ok()) return right_source.error();

  std::unique_ptr<StereoBoardSource> source(new StereoBoardSource());
  source->left_ = std::move(left_source).value();
  source->right_ = std::move(right_source).value();
  source->left_poses_ = std::move(poses);
  source->right_from_left_ = right_from_left;
  source->hold_s_ = std::max(0.2, request.hold_s);
  source->start_ = std::chrono::steady_clock::now();
  char text[200];
  std::snprintf(text, sizeof(text), "simulated stereo pair %s | %s (%dx%d each, baseline %.2f mm) and a held %dx%d board",
                left_name.c_str(), right_name.c_str(), left->width, left->height, right_from_left.translation.norm(),
                request.board_cols, request.board_rows);
  source->description_ = text;
  return source;
}

Expected<robot::Frame> StereoBoardSource::Next(std::chrono::milliseconds timeout) {
  std::lock_guard lock(mutex_);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const Rigid3& pose = left_poses_[static_cast<size_t>(elapsed / hold_s_) % left_poses_.size()];
  left_->SetPose(pose);
  right_->SetPose(right_from_left_ * pose);
  auto left = left_->Next(timeout);
  if (!left.ok()) return left.error();
  auto right = right_->Next(timeout);
  if (!right.ok()) return right.error();
  robot::Frame frame = std::move(left).value();
  cv::Mat both;
  cv::hconcat(frame.image, right->image, both);
  frame.image = both;
  return frame;
}

std::string StereoBoardSource::Describe() const { return description_; }

}  // namespace anthesis::gui
