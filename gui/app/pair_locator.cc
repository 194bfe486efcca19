#include "gui/app/pair_locator.h"

#include <algorithm>
#include <cmath>

#include "calibration/base/timing.h"
#include "vision/disparity.h"
#include "vision/disparity_visual.h"
#include "vision/flower_locator.h"
#include "vision/stereo_rectification.h"

namespace anthesis::gui {

namespace {

// The working range `anthesis locate` searches by default (gui/cli/locate_command.cc).
constexpr double kBinocularMinDepthMm = 120.0;
constexpr double kBinocularMaxDepthMm = 700.0;
constexpr double kTwoViewMinDepthMm = 150.0;
constexpr double kTwoViewMaxDepthMm = 450.0;
constexpr double kCloudMaxDepthMm = 3000.0;

Expected<vision::RectifiedStereo> MakeStereo(const PairInput& input) {
  if (input.binocular) return vision::RectifiedStereo::Create(input.first_camera, input.second_camera, input.second_from_first);
  // One camera moved: the second optical centre in the first camera's frame, and its turn.
  const Rigid3 first_from_second = input.second_from_first.Inverse();
  return vision::RectifiedStereo::FromMotion(input.first_camera, first_from_second.translation,
                                             input.second_from_first.RotationMatrix());
}

LocatedFlower ToGantry(const vision::LocatedFlower& f, const Rigid3& gantry_from_camera, double focal_px) {
  LocatedFlower out;
  out.id = f.id;
  out.located = f.status == vision::LocateStatus::kLocated && f.pistil_mm.allFinite();
  out.axis_source = vision::AxisSourceName(f.axis_source);
  if (!out.located) {
    out.status = std::string("not located: ") + vision::LocateStatusName(f.status) + (f.reason.empty() ? "" : " (" + f.reason + ")");
    return out;
  }
  out.status = "located";
  const Eigen::Matrix3d r = gantry_from_camera.RotationMatrix();
  // The station draws and approaches along an axis that faces the camera.
  Eigen::Vector3d axis = f.growth_axis.allFinite() ? f.growth_axis.normalized() : Eigen::Vector3d(-f.pistil_mm.normalized());
  if (axis.dot(-f.pistil_mm) < 0.0) axis = -axis;
  if (!f.growth_axis.allFinite()) out.status += ", axis facing the camera (no growth axis)";
  out.pistil = gantry_from_camera * f.pistil_mm;
  out.growth_axis = (r * axis).normalized();
  out.covariance = f.pistil_covariance_mm2.allFinite() && f.pistil_covariance_mm2.trace() > 0.0
                       ? Eigen::Matrix3d(r * f.pistil_covariance_mm2 * r.transpose())
                       : Eigen::Matrix3d::Identity();
  out.depth_mm = f.pistil_mm.z();
  out.disparity_px = f.disparity_px;
  out.disparity_sigma_px = f.disparity_sigma_px;
  const double half_box_px = 0.5 * std::max(f.bbox.width, f.bbox.height);
  out.radius_mm = std::clamp(half_box_px * f.pistil_mm.z() / std::max(1.0, focal_px), 5.0, 80.0);
  return out;
}

}  // namespace

Expected<PairResult> LocatePair(const PairInput& input, const Progress& progress) {
  Stopwatch total;
  if (input.first_bgr.empty() || input.second_bgr.empty() || input.first_bgr.size() != input.second_bgr.size() ||
      input.first_bgr.type() != CV_8UC3 || input.second_bgr.type() != CV_8UC3) {
    return MakeError(ErrorCode::kInvalidArgument, "a view pair needs two colour images of the same size");
  }
  progress.Report(0.05, "rectifying");
  auto stereo = MakeStereo(input);
  if (!stereo.ok()) return stereo.error();
  const vision::RectifiedRig& rig = stereo->rig();

  // The flowers, exactly as `anthesis locate` finds them.
  vision::LocatorOptions options;
  options.detector.species = input.species;
  options.min_depth_mm = input.binocular ? kBinocularMinDepthMm : kTwoViewMinDepthMm;
  options.max_depth_mm = input.binocular ? kBinocularMaxDepthMm : kTwoViewMaxDepthMm;
  auto locator = vision::FlowerLocator::Create(*stereo, options);
  if (!locator.ok()) return locator.error();
  progress.Report(0.1, "locating flowers");
  if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
  Stopwatch locate_clock;
  Expected<vision::LocateResult> located =
      input.binocular ? locator->LocateBinocular(input.first_bgr, input.second_bgr)
      : input.detections ? locator->LocateTwoView(input.first_bgr, input.second_bgr, *input.detections)
                         : locator->LocateTwoView(input.first_bgr, input.second_bgr);
  if (!located.ok()) return located.error();
  PairResult result;
  result.locate_ms = locate_clock.ElapsedMs();
  result.baseline_mm = rig.baseline_mm;
  for (const auto& f : located->flowers) result.flowers.push_back(ToGantry(f, input.gantry_from_first_camera, rig.focal_px));

  // The operator's depth view and cloud: the whole rectified pair over the same working range.
  progress.Report(0.5, "disparity");
  if (progress.Cancelled()) return Error{ErrorCode::kCancelled, "cancelled"};
  cv::Mat left, right;
  ANTHESIS_RETURN_IF_ERROR(stereo->Rectify(input.first_bgr, input.second_bgr, left, right));
  const double nearest_disparity = rig.focal_px * rig.baseline_mm / options.min_depth_mm;
  int max_disparity = static_cast<int>(std::ceil((nearest_disparity + 1.0) / 16.0)) * 16 - 1;  // the matcher's SIMD width
  max_disparity = std::clamp(max_disparity, 15, std::min(255, left.cols - 2));
  result.max_disparity_px = max_disparity;
  vision::DisparityOptions disparity_options;
  disparity_options.method = vision::DisparityMethod::kSgm;
  disparity_options.max_disparity = max_disparity;
  disparity_options.threads = 2;
  Stopwatch disparity_clock;
  auto disparity = vision::ComputeDisparity(left, right, disparity_options);
  if (!disparity.ok()) return disparity.error();
  result.disparity_ms = disparity_clock.ElapsedMs();
  result.density = disparity->density;
  const cv::Mat& disp = disparity->disparity;
  result.depth_bgr = vision::ColorizeDisparity(disp, static_cast<float>(max_disparity));

  progress.Report(0.85, "point cloud");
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
      if (!point.ok() || point->z() > kCloudMaxDepthMm) continue;
      cloud->points.push_back((gantry_from_camera * *point).cast<float>());
      cloud->colours.push_back({colours[x][2], colours[x][1], colours[x][0]});
    }
  }
  result.cloud = cloud;
  result.total_ms = total.ElapsedMs();
  progress.Report(1.0, "done");
  return result;
}

}  // namespace anthesis::gui
