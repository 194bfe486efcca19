// Rectification of two views so that matching points share an image row: a calibrated
// binocular pair (paper H), or two frames of one camera moved by the gantry (paper C) when the
// move is not a pure x translation. Both rectified views get one rotation (x along the
// baseline, z as close to the left camera's axis as possible) and one pinhole matrix; lens
// distortion is removed on the way.
//
// The first view is the reference ("left"): disparity maps and flower positions refer to it.
// When the second view lies to its left, the rectified pair is mirrored left-right so the
// matcher still sees x_right = x_left - d; LeftToRectified / RectifiedToLeft hide this.
#pragma once

#include <Eigen/Core>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"
#include "vision/triangulation.h"

namespace anthesis::vision {

struct RectificationOptions {
  // Reject moves more than this far (degrees) out of the image plane: forward motion puts the
  // epipole inside the image and cannot be rectified into a usable pair.
  double max_out_of_plane_deg = 45.0;
  // Treat a pair as already rectified (no remapping) when the rotation is below this (deg),
  // the lenses are distortion-free and the intrinsics agree.
  double identity_tolerance_deg = 1e-3;
  // Largest rectified image side, as a multiple of the original's (limits strong rotations).
  double max_size_factor = 1.5;

  Status Validate() const;
};

class RectifiedStereo {
 public:
  // Binocular pair: right_from_left maps left-camera coordinates to right-camera ones (mm).
  static Expected<RectifiedStereo> Create(const calibration::CameraModel& left,
                                          const calibration::CameraModel& right, const Rigid3& right_from_left,
                                          const RectificationOptions& options = {});
  // One camera moved between the views: the second optical centre sits at
  // `motion_in_camera_mm` in the first view's camera frame, turned by second_from_first.
  static Expected<RectifiedStereo> FromMotion(const calibration::CameraModel& camera,
                                              const Eigen::Vector3d& motion_in_camera_mm,
                                              const Eigen::Matrix3d& second_from_first = Eigen::Matrix3d::Identity(),
                                              const RectificationOptions& options = {});

  // Rectified images (same type as the inputs, size image_size()); no copy when the pair
  // needs no remapping.
  Status Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rectified, cv::Mat& right_rectified) const;
  // The same only inside `regions` of the rectified frame (clipped to it; overlapping ones
  // merged), 0 elsewhere: what disparity in a few flower ROIs needs, for a fraction of the
  // cost of whole frames. Errors as Rectify.
  Status RectifyRegions(const cv::Mat& left, const cv::Mat& right, const std::vector<cv::Rect>& regions,
                        cv::Mat& left_rectified, cv::Mat& right_rectified) const;
  // The regions RectifyRegions remaps: clipped to the rectified frame, overlapping ones
  // replaced by their bounding box until none overlap (empty ones dropped).
  std::vector<cv::Rect> MergedRegions(const std::vector<cv::Rect>& regions) const;
  // One view (`right_view`: the second) rectified inside `region` only (within the frame),
  // written into that part of `rectified` (image_size(), the image's type; the rest untouched):
  // the pixels Rectify gives there. For splitting RectifyRegions' work between threads.
  Status RectifyRegionInto(bool right_view, const cv::Mat& image, const cv::Rect& region, cv::Mat& rectified) const;
  // A mask (CV_8UC1) of the left image carried into rectified coordinates (nearest neighbour).
  cv::Mat RectifyLeftMask(const cv::Mat& mask) const;
  // The same only inside `regions` (as RectifyRegions), 0 elsewhere.
  cv::Mat RectifyLeftMaskRegions(const cv::Mat& mask, const std::vector<cv::Rect>& regions) const;
  cv::Mat RectifyRightMask(const cv::Mat& mask) const;

  // Left-image pixel (distorted, original) -> rectified pixel of the left view.
  Eigen::Vector2d LeftToRectified(const Eigen::Vector2d& left_px) const;
  // Right-image pixel (distorted, original) -> rectified pixel of the right view.
  Eigen::Vector2d RightToRectified(const Eigen::Vector2d& right_px) const;
  // Rectified pixel of the left / right view -> pixel of the original (distorted) image: the
  // inverses of LeftToRectified / RightToRectified (NaN behind the camera).
  Eigen::Vector2d RectifiedToLeftPixel(const Eigen::Vector2d& rectified_px) const;
  Eigen::Vector2d RectifiedToRightPixel(const Eigen::Vector2d& rectified_px) const;
  // Rectified left pixel + disparity -> point in the original left camera frame (mm).
  Expected<Eigen::Vector3d> RectifiedToLeft(const Eigen::Vector2d& rectified_px, double disparity_px) const;
  // Point in the original left camera frame -> rectified left pixel and disparity.
  Expected<RectifiedObservation> LeftPointToRectified(const Eigen::Vector3d& point_in_left_mm) const;
  // Rotation of the rectified frame relative to the original left camera frame.
  const Eigen::Matrix3d& rect_from_left() const { return rect_from_left_; }
  const Eigen::Matrix3d& rect_from_right() const { return rect_from_right_; }

  // The rectified geometry in the (unmirrored) rectified frame, for triangulation and depth.
  const RectifiedRig& rig() const { return rig_; }
  cv::Size image_size() const { return size_; }
  const calibration::CameraModel& left_camera() const { return left_; }
  const calibration::CameraModel& right_camera() const { return right_; }
  bool mirrored() const { return mirrored_; }
  bool identity() const { return identity_; }
  // Angle (deg) the views were turned by to rectify them.
  double rotation_deg() const { return rotation_deg_; }

 private:
  Eigen::Vector2d ToRectified(const calibration::CameraModel& camera, const Eigen::Matrix3d& rect_from_camera,
                              const Eigen::Vector2d& px) const;
  Eigen::Vector2d FromRectified(const calibration::CameraModel& camera, const Eigen::Matrix3d& rect_from_camera,
                                Eigen::Vector2d rectified_px) const;

  calibration::CameraModel left_;
  calibration::CameraModel right_;
  RectifiedRig rig_;
  cv::Size size_;
  Eigen::Matrix3d rect_from_left_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d rect_from_right_ = Eigen::Matrix3d::Identity();
  bool mirrored_ = false;
  bool identity_ = false;
  double rotation_deg_ = 0.0;
  cv::Mat left_map_x_, left_map_y_, right_map_x_, right_map_y_;  // fixed point: CV_16SC2 + CV_16UC1
};

}  // namespace anthesis::vision
