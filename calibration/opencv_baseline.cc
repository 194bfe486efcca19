#include "calibration/opencv_baseline.h"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"

namespace anthesis::calibration {

namespace {

struct OpenCvFit {
  cv::Mat k;
  cv::Mat d;
  double rms = 0.0;
};

Expected<OpenCvFit> Fit(const std::vector<const BoardObservation*>& views, LensModel lens) {
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const BoardObservation* v : views) {
    object_points.push_back(BoardPointsCv(*v));
    image_points.push_back(CornersCv(*v));
  }
  OpenCvFit fit;
  std::vector<cv::Mat> rvecs;
  std::vector<cv::Mat> tvecs;
  try {
    if (lens == LensModel::kFisheye) {
      cv::Matx33d k;
      cv::Vec4d d;
      fit.rms = cv::fisheye::calibrate(object_points, image_points, views[0]->image_size, k, d, rvecs, tvecs,
                                       cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW);
      fit.k = cv::Mat(k).clone();
      fit.d = cv::Mat(d).clone();
    } else {
      const int flags = lens == LensModel::kPinhole8 ? cv::CALIB_RATIONAL_MODEL : 0;
      fit.rms = cv::calibrateCamera(object_points, image_points, views[0]->image_size, fit.k, fit.d, rvecs, tvecs, flags);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kFailedPrecondition, std::string("OpenCV calibration failed: ") + e.what());
  }
  return fit;
}

// RMS of a view reprojected after posing it with solvePnP under fixed intrinsics.
Expected<double> HeldOutSquaredSum(const OpenCvFit& fit, const BoardObservation& view, LensModel lens, int* count) {
  const std::vector<cv::Point3f> board = BoardPointsCv(view);
  const std::vector<cv::Point2f> corners = CornersCv(view);
  cv::Mat rvec;
  cv::Mat tvec;
  std::vector<cv::Point2f> projected;
  try {
    if (lens == LensModel::kFisheye) {
      std::vector<cv::Point2f> undistorted;
      cv::fisheye::undistortPoints(corners, undistorted, fit.k, fit.d);
      cv::solvePnP(board, undistorted, cv::Matx33d::eye(), cv::noArray(), rvec, tvec);
      cv::fisheye::projectPoints(board, projected, rvec, tvec, fit.k, fit.d);
    } else {
      cv::solvePnP(board, corners, fit.k, fit.d, rvec, tvec);
      cv::projectPoints(board, rvec, tvec, fit.k, fit.d, projected);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kFailedPrecondition, std::string("OpenCV pose failed: ") + e.what());
  }
  double sum = 0.0;
  for (size_t i = 0; i < corners.size(); ++i) sum += std::pow(cv::norm(corners[i] - projected[i]), 2);
  *count += static_cast<int>(corners.size());
  return sum;
}

}  // namespace

Expected<OpenCvBaseline> PlainOpenCvCalibration(const std::vector<BoardObservation>& views, LensModel lens, int folds) {
  if (views.size() < 4) return MakeError(ErrorCode::kFailedPrecondition, "the OpenCV baseline needs at least 4 views");
  for (const BoardObservation& v : views) ANTHESIS_RETURN_IF_ERROR(v.Validate());
  std::vector<const BoardObservation*> all;
  for (const BoardObservation& v : views) all.push_back(&v);
  auto full = Fit(all, lens);
  if (!full.ok()) return full.error();
  OpenCvBaseline baseline;
  baseline.views = static_cast<int>(views.size());
  baseline.rms_px = full->rms;
  baseline.camera.width = views[0].image_size.width;
  baseline.camera.height = views[0].image_size.height;
  baseline.camera.lens = lens;
  cv::Mat k;
  full->k.convertTo(k, CV_64F);
  baseline.camera.fx = k.at<double>(0, 0);
  baseline.camera.fy = k.at<double>(1, 1);
  baseline.camera.cx = k.at<double>(0, 2);
  baseline.camera.cy = k.at<double>(1, 2);
  cv::Mat d;
  full->d.convertTo(d, CV_64F);
  d = d.reshape(1, 1);
  baseline.camera.distortion.assign(static_cast<size_t>(DistortionCount(lens)), 0.0);
  for (int i = 0; i < std::min(d.cols, DistortionCount(lens)); ++i) baseline.camera.distortion[static_cast<size_t>(i)] = d.at<double>(0, i);

  folds = std::clamp<int>(folds, 2, static_cast<int>(views.size()));
  double sum = 0.0;
  int count = 0;
  for (int fold = 0; fold < folds; ++fold) {
    std::vector<const BoardObservation*> train;
    for (size_t i = 0; i < views.size(); ++i) {
      if (static_cast<int>(i) % folds != fold) train.push_back(&views[i]);
    }
    auto fit = Fit(train, lens);
    if (!fit.ok()) continue;
    for (size_t i = 0; i < views.size(); ++i) {
      if (static_cast<int>(i) % folds != fold) continue;
      auto s = HeldOutSquaredSum(*fit, views[i], lens, &count);
      if (s.ok()) sum += *s;
    }
  }
  if (count == 0) return MakeError(ErrorCode::kFailedPrecondition, "no fold of the OpenCV baseline could be solved");
  baseline.heldout_rms_px = std::sqrt(sum / count);
  return baseline;
}

Expected<ChessboardDetection> PlainOpenCvDetect(const cv::Mat& image, const ChessboardSpec& board) {
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  const Stopwatch timer;
  auto gray_or = GrayForDetection(image, "plain OpenCV detection");
  if (!gray_or.ok()) return gray_or.error();
  const cv::Mat gray = std::move(gray_or).value();
  ChessboardDetection result;
  result.image_size = image.size();
  try {
    std::vector<cv::Point2f> corners;
    if (cv::findChessboardCorners(gray, board.PatternSize(), corners,
                                  cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
      result.found = true;
      result.detector = ChessboardDetector::kClassic;
      result.corners = std::move(corners);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("OpenCV chessboard detection failed: ") + e.what());
  }
  result.detection_ms = timer.ElapsedMs();
  return result;
}

}  // namespace anthesis::calibration
