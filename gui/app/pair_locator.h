// The located flowers of one view pair from the product's locator (vision/flower_locator.h,
// with the options `anthesis locate` uses), so the station shows exactly what the command
// computes: a binocular pair (paper H) or one camera moved by the gantry (paper C). Beside it,
// for the operator's depth view and the 3D point cloud, a full-frame SGM disparity of the same
// rectified pair. Runs on a worker (one to three seconds on this machine).
//
// Frames: results are in the gantry frame (mm) through gantry_from_first_camera.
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
  bool binocular = false;           // two cameras (else one camera moved between the views)
  vision::Species species = vision::Species::kCantaloupe;
  // Of the first view, for a one-camera pair (the binocular locator detects in both views).
  std::shared_ptr<const vision::DetectionResult> detections;
  double point_step_px = 3.0;       // point cloud sampling
};

struct LocatedFlower {
  int id = -1;  // the first view's detection id
  bool located = false;
  std::string status;  // "located", or why not (the locator's status and reason)
  Eigen::Vector3d pistil = Eigen::Vector3d::Zero();       // gantry frame, mm
  Eigen::Vector3d growth_axis = Eigen::Vector3d::UnitZ();  // unit, gantry frame, facing the camera
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // mm^2, gantry frame
  double depth_mm = 0.0;       // along the first camera's optical axis
  double disparity_px = 0.0;
  double disparity_sigma_px = 0.0;
  double radius_mm = 20.0;     // from the detection's box at that depth
  std::string axis_source;     // petal_plane, ellipse or none (then facing the camera)
};

struct PairResult {
  cv::Mat depth_bgr;  // colour disparity of the rectified first view (near = warm, invalid black)
  std::shared_ptr<ScenePointCloud> cloud;  // gantry frame
  std::vector<LocatedFlower> flowers;
  double baseline_mm = 0.0;
  double density = 0.0;       // valid disparities / pixels of the full-frame disparity
  int max_disparity_px = 0;
  double disparity_ms = 0.0;  // the full-frame disparity (depth view and cloud)
  double locate_ms = 0.0;     // the locator
  double total_ms = 0.0;
};

Expected<PairResult> LocatePair(const PairInput& input, const Progress& progress);

}  // namespace anthesis::gui
