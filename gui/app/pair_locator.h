// The depth view and the located flowers of one view pair, from the stereo module's pieces:
// rectification (a binocular pair, or one camera moved by the gantry), SGM disparity, robust
// region disparity at each flower's pistil, triangulation with its covariance, and the growth
// axis as the normal of the flower's own 3D points. Runs on a worker (a few hundred ms).
//
// Frames: results are in the gantry frame (mm) through gantry_from_first_camera.
// This composes vision/ building blocks because no higher-level "locate" API is published yet;
// it should move behind the stereo module's locate call once that exists.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/base/progress.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"
#include "gui/app/scene_content.h"
#include "vision/detector.h"

namespace anthesis::gui {

struct PairInput {
  cv::Mat first_bgr;   // reference view (CV_8UC3)
  cv::Mat second_bgr;  // second view, same size
  calibration::CameraModel first_camera;
  calibration::CameraModel second_camera;
  Rigid3 second_from_first;         // second camera frame from first camera frame (mm)
  Rigid3 gantry_from_first_camera;  // where the first camera was
  std::shared_ptr<const vision::DetectionResult> detections;  // of the first view
  double nearest_depth_mm = 150.0;  // sets the disparity search range
  double point_step_px = 3.0;       // point cloud sampling
};

struct LocatedFlower {
  int id = -1;  // the first view's detection id
  bool located = false;
  std::string status;  // "located", or why not ("too few valid disparities at the pistil")
  Eigen::Vector3d pistil = Eigen::Vector3d::Zero();       // gantry frame, mm
  Eigen::Vector3d growth_axis = Eigen::Vector3d::UnitZ();  // unit, gantry frame, facing the camera
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // mm^2, gantry frame
  double depth_mm = 0.0;       // along the first camera's optical axis
  double disparity_px = 0.0;
  double disparity_sigma_px = 0.0;
  double radius_mm = 20.0;     // from the ellipse's semi-major axis at that depth
};

struct PairResult {
  cv::Mat depth_bgr;  // colour disparity of the rectified first view (near = warm, invalid black)
  std::shared_ptr<ScenePointCloud> cloud;  // gantry frame
  std::vector<LocatedFlower> flowers;
  double baseline_mm = 0.0;
  double density = 0.0;       // valid disparities / pixels
  int max_disparity_px = 0;
  double disparity_ms = 0.0;
  double total_ms = 0.0;
};

Expected<PairResult> LocatePair(const PairInput& input, const Progress& progress);

}  // namespace anthesis::gui
