#include "gui/app/pair_locator.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/disparity.h"
#include "vision/disparity_visual.h"
#include "vision/region_depth.h"
#include "vision/stereo_rectification.h"

namespace anthesis::gui {

namespace {

constexpr double kPixelSigma = 0.5;       // key-point position error, px (each axis)
constexpr double kMinDisparitySigma = 0.05;
constexpr int kMinAxisPoints = 20;

// Covariance of RectifiedToLeft(u, v, d) from independent errors of u, v and d, by central
// differences of the exact mapping (so mirrored pairs and rotated rectifications are handled).
Expected<Eigen::Matrix3d> PointCovariance(const vision::RectifiedStereo& stereo, const Eigen::Vector2d& px,
                                          double d, double sigma_d) {
  Eigen::Matrix3d jacobian;
  const double steps[3] = {0.25, 0.25, std::max(0.05, 0.02 * d)};
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector2d p_plus = px, p_minus = px;
    double d_plus = d, d_minus = d;
    if (k < 2) {
      p_plus[k] += steps[k];
      p_minus[k] -= steps[k];
    } else {
      d_plus += steps[k];
      d_minus -= steps[k];
    }
    auto a = stereo.RectifiedToLeft(p_plus, d_plus);
    auto b = stereo.RectifiedToLeft(p_minus, d_minus);
    if (!a.ok()) return a.error();
    if (!b.ok()) return b.error();
    jacobian.col(k) = (*a - *b) / (2.0 * steps[k]);
  }
  const Eigen::Vector3d sigmas(kPixelSigma, kPixelSigma, std::max(sigma_d, kMinDisparitySigma));
  const Eigen::Matrix3d input = sigmas.cwiseAbs2().asDiagonal();
  return Eigen::Matrix3d(jacobian * input * jacobian.transpose());
}

cv::Mat FlowerMask(const cv::Size& size, const vision::FlowerDetection& flower) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  if (flower.contour.size() >= 3) {
    std::vector<std::vector<cv::Point>> contours = {flower.contour};
    cv::drawContours(mask, contours, 0, 255, cv::FILLED);
  } else {
    cv::rectangle(mask, flower.bbox, 255, cv::FILLED);
  }
  return mask;
}

}  // namespace

Expected<PairResult> LocatePair(const PairInput& input, const Progress& progress) {
  Stopwatch total;
  if (input.first_bgr.empty() || input.second_bgr.empty() || input.first_bgr.size() != input.second_bgr.size() ||
      input.first_bgr.type() != CV_8UC3 || input.second_bgr.type() != CV_8UC3) {
    return MakeError(ErrorCode::kInvalidArgument, "a view pair needs two colour images of the same size");
  }
  progress.Report(0.05, "rectifying");
  auto stereo = vision::RectifiedStereo::Create(input.first_camera, input.second_camera, input.second_from_first);
  if (!stereo.ok()) return stereo.error();
  cv::Mat left, right;
  ANTHESIS_RETURN_IF_ERROR(stereo->Rectify(input.first_bgr, input.second_bgr, left, right));
  const vision::RectifiedRig& rig = stereo->rig();

  PairResult result;
  result.baseline_mm = rig.baseline_mm;
  // Search as far as the nearest working depth needs, in steps of 16 (the matcher's SIMD width).
  const double nearest_disparity = rig.focal_px * rig.baseline_mm / std::max(50.0, input.nearest_depth_mm);
  int max_disparity = static_cast<int>(std::ceil((nearest_disparity + 1.0) / 16.0)) * 16 - 1;
  max_disparity = std::clamp(max_disparity, 15, std::min(255, left.cols - 2));
  result.max_disparity_px = max_disparity;

  progress.Report(0.15, "disparity");
  if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
  vision::DisparityOptions options;
  options.method = vision::DisparityMethod::kSgm;
  options.max_disparity = max_disparity;
  options.threads = 2;
  Stopwatch disparity_clock;
  auto disparity = vision::ComputeDisparity(left, right, options);
  if (!disparity.ok()) return disparity.error();
  result.disparity_ms = disparity_clock.ElapsedMs();
  result.density = disparity->density;
  const cv::Mat& disp = disparity->disparity;
  result.depth_bgr = vision::ColorizeDisparity(disp, static_cast<float>(max_disparity));

  progress.Report(0.7, "point cloud");
  if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
  const Rigid3& gantry_from_camera = input.gantry_from_first_camera;
  auto cloud = std::make_shared<ScenePointCloud>();
  const int step = std::max(1, static_cast<int>(input.point_step_px));
  for (int y = 0; y < disp.rows; y += step) {
    const float* row = disp.ptr<float>(y);
    const cv::Vec3b* colours = left.ptr<cv::Vec3b>(y);
    for (int x = 0; x < disp.cols; x += step) {
      const float d = row[x];
      if (!vision::IsValidDisparity(d) || d <= 0.5f) continue;
      auto point = stereo->RectifiedToLeft(Eigen::Vector2d(x, y), d);
      if (!point.ok() || point->z() > 3000.0) continue;
      cloud->points.push_back((gantry_from_camera * *point).cast<float>());
      cloud->colours.push_back({colours[x][2], colours[x][1], colours[x][0]});
    }
  }
  result.cloud = cloud;

  progress.Report(0.85, "locating flowers");
  if (input.detections) {
    const cv::Size size = input.first_bgr.size();
    for (const auto& flower : input.detections->flowers) {
      LocatedFlower located;
      located.id = flower.id;
      const cv::Mat flower_mask = FlowerMask(size, flower);
      const cv::Mat flower_rect = stereo->RectifyLeftMask(flower_mask);
      // Depth at the pistil: the median disparity of a small disc around A, inside the flower.
      const double radius = std::max(3.0, 0.3 * flower.ellipse.semi_minor_px);
      cv::Mat pistil_mask = cv::Mat::zeros(size, CV_8UC1);
      cv::circle(pistil_mask, cv::Point(static_cast<int>(std::lround(flower.pistil.x)),
                                        static_cast<int>(std::lround(flower.pistil.y))),
                 static_cast<int>(std::lround(radius)), 255, cv::FILLED);
      pistil_mask &= flower_mask;
      auto region = vision::RobustRegionDisparity(disp, stereo->RectifyLeftMask(pistil_mask));
      std::string how = "located";
      if (!region.ok()) {
        region = vision::RobustRegionDisparity(disp, flower_rect);
        how = "located (depth from the whole flower: too few disparities at the pistil)";
      }
      if (!region.ok()) {
        located.status = "not located: " + region.error().message;
        result.flowers.push_back(located);
        continue;
      }
      const Eigen::Vector2d a_rect = stereo->LeftToRectified(Eigen::Vector2d(flower.pistil.x, flower.pistil.y));
      auto pistil = stereo->RectifiedToLeft(a_rect, region->disparity_px);
      if (!pistil.ok()) {
        located.status = "not located: " + pistil.error().message;
        result.flowers.push_back(located);
        continue;
      }
      // Growth axis: the normal of the flower's own 3D points, turned towards the camera.
      std::vector<Eigen::Vector3d> points;
      for (int y = 0; y < flower_rect.rows; y += 2) {
        const uchar* m = flower_rect.ptr<uchar>(y);
        const float* row = disp.ptr<float>(y);
        for (int x = 0; x < flower_rect.cols; x += 2) {
          if (m[x] == 0 || !vision::IsValidDisparity(row[x]) || row[x] <= 0.5f) continue;
          auto p = stereo->RectifiedToLeft(Eigen::Vector2d(x, y), row[x]);
          if (p.ok() && std::abs(p->z() - pistil->z()) < 60.0) points.push_back(*p);
        }
      }
      Eigen::Vector3d axis = -Eigen::Vector3d::UnitZ();
      if (static_cast<int>(points.size()) >= kMinAxisPoints) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const auto& p : points) mean += p;
        mean /= static_cast<double>(points.size());
        Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
        for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
        axis = solver.eigenvectors().col(0);
        if (axis.dot(-mean) < 0) axis = -axis;
      } else {
        how += ", axis facing the camera (too few 3D points for a plane)";
      }
      auto covariance = PointCovariance(*stereo, a_rect, region->disparity_px, region->sigma_px);
      const Eigen::Matrix3d r = gantry_from_camera.RotationMatrix();
      located.located = true;
      located.status = how;
      located.pistil = gantry_from_camera * *pistil;
      located.growth_axis = (r * axis).normalized();
      located.covariance = covariance.ok() ? Eigen::Matrix3d(r * *covariance * r.transpose())
                                           : Eigen::Matrix3d::Identity();
      located.depth_mm = pistil->z();
      located.disparity_px = region->disparity_px;
      located.disparity_sigma_px = region->sigma_px;
      located.radius_mm = std::clamp(flower.ellipse.semi_major_px * pistil->z() / rig.focal_px, 5.0, 80.0);
      result.flowers.push_back(located);
    }
  }
  result.total_ms = total.ElapsedMs();
  progress.Report(1.0, "done");
  return result;
}

}  // namespace anthesis::gui
