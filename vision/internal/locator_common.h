// Helpers shared by the two-view (paper C) and binocular (paper H) flower locators: rays,
// covariances and axes in the reference camera frame, detection labels, the detector's
// monocular growth axis.
#pragma once

#include <cmath>
#include <cstddef>
#include <map>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "vision/detector.h"
#include "vision/flower_locator.h"
#include "vision/stereo_rectification.h"

namespace anthesis::vision::internal {

inline constexpr double kPi = 3.14159265358979323846;
inline const Eigen::Vector3d kNaN3 = Eigen::Vector3d::Constant(std::nan(""));

// Unit ray of a rectified pixel in the rectified frame (unmirrored).
Eigen::Vector3d RectifiedRay(const RectifiedStereo& s, Eigen::Vector2d p);

// Angle (deg) between the axis and the direction from the point to the camera centre.
double TiltDeg(const Eigen::Vector3d& point, const Eigen::Vector3d& axis);

// The point of the line a + s n nearest to the ray t r (t > 0), or NaN when they are parallel.
Eigen::Vector3d NearestOnAxis(const Eigen::Vector3d& a, const Eigen::Vector3d& n, const Eigen::Vector3d& r);

// 3x3 covariance of the point triangulated at rectified pixel p with disparity d, in the
// reference camera frame.
Eigen::Matrix3d CovarianceInLeft(const RectifiedStereo& s, Eigen::Vector2d p, double d, double pixel_sigma,
                                 double disparity_sigma, double baseline_sigma);

// Labels of the detections drawn from their contours (CV_16UC1), so every flower's own pixels
// are known even where flowers touch.
cv::Mat LabelImage(const DetectionResult& d, cv::Size size);

// LabelImage(d, size) where `mask` (CV_8UC1 of that size) is set and 0 elsewhere, without the
// outlines that have no masked pixel in their box and clearing only the outlines' boxes.
cv::Mat MaskedLabelImage(const DetectionResult& d, cv::Size size, const cv::Mat& mask);

// The bounding box of each label's pixels (CV_16UC1 labels, 0 = none), in one scan of the image.
std::map<int, cv::Rect> LabelBoxes(const cv::Mat& labels);

// The detector's monocular growth axis (camera frame) and its expected error (rad): the
// image direction's error scaled by sin(tilt), and the tilt's from the outline's axis ratio
// (its noise grows with the outline's asymmetry; d tilt = d(b/a) / sin(tilt)).
struct MonocularAxis {
  Eigen::Vector3d axis = Eigen::Vector3d::Constant(std::nan(""));
  double sigma_rad = std::nan("");
};
MonocularAxis MonocularAxisOf(const FlowerDetection& f, const GrowthAxisOptions& o);

// A located flower's fields copied from its detection (id, box, A, B, score).
LocatedFlower FromDetection(const FlowerDetection& f);

// The matcher's disparities in the ROIs (as StereoMatcher::ComputeInRois gives them: +inf
// outside, later ROIs' values over earlier ones'), with both cores busy: ComputeInRois gives
// each of several ROIs to one core (largest first), which leaves the other idle when one ROI
// outweighs the rest (a stamen searched over the whole range, or two or three flowers of a
// size), while a ROI computed alone is split between the cores. So the ROIs whose separate,
// split run shortens the estimated schedule (RoisToRunAlone) run alone first, the rest
// together. Each ROI's values come from its own crop either way: the same map.
Expected<cv::Mat> BalancedRoiDisparity(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                       const std::vector<DisparityRoi>& rois);
// The same into the caller's map (CV_32FC1 of the left image's size), as
// StereoMatcher::ComputeInRoisInto: the ROIs' values, later ROIs' over earlier ones', pixels
// outside them kept.
Status BalancedRoiDisparityInto(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                const std::vector<DisparityRoi>& rois, cv::Mat& disparity);

// Work of one ROI for the matcher: its crop (the ROI with the census, aggregation and SGM
// run-in context, and its disparity range to the left, as StereoMatcher::ComputeInRois cuts
// it) times its disparities plus a census's worth (8).
double RoiCost(const DisparityRoi& roi, const DisparityOptions& o, cv::Size image);

// How many of the largest ROIs (costs sorted largest first: crop pixels x disparities) to run
// alone, by an estimate of the two cores' schedule; 0 = all together.
size_t RoisToRunAlone(const std::vector<double>& sorted_costs);

}  // namespace anthesis::vision::internal
