#include "calibration/mono_calibration.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

#include "calibration/base/timing.h"
#include "calibration/internal/mono_bundle.h"
#include "calibration/internal/pose_params.h"

namespace anthesis::calibration {

using internal::BundleSettings;
using internal::CornerSelection;
using internal::MonoBundleState;

const char* RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone: return "none";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "none";
}

Expected<RobustLoss> ParseRobustLoss(const std::string& name) {
  if (name == "none") return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  return MakeError(ErrorCode::kInvalidArgument, "unknown robust loss '" + name + "' (use none, huber or cauchy)");
}

Status SolveOptions::Validate() const {
  if (!(loss_scale_px > 0) || !std::isfinite(loss_scale_px)) {
    return MakeError(ErrorCode::kInvalidArgument, "robust loss scale must be a positive number of pixels");
  }
  if (max_outlier_rounds < 0 || max_outlier_rounds > 50) {
    return MakeError(ErrorCode::kInvalidArgument, "outlier rounds must be 0..50");
  }
  if (!(outlier_sigmas >= 2.0) || !std::isfinite(outlier_sigmas)) {
    return MakeError(ErrorCode::kInvalidArgument, "outlier threshold must be at least 2 sigmas");
  }
  if (!(min_outlier_threshold_px >= 0) || !std::isfinite(min_outlier_threshold_px)) {
    return MakeError(ErrorCode::kInvalidArgument, "minimum outlier threshold must be >= 0 pixels");
  }
  if (!(min_view_inlier_fraction >= 0 && min_view_inlier_fraction <= 1)) {
    return MakeError(ErrorCode::kInvalidArgument, "minimum view inlier fraction must be in [0, 1]");
  }
  if (!(rational_prior_sigma >= 0) || !std::isfinite(rational_prior_sigma)) {
    return MakeError(ErrorCode::kInvalidArgument, "rational prior sigma must be >= 0 (0 = off)");
  }
  if (max_iterations < 1 || num_threads < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "iterations and threads must be positive");
  }
  return Status::Ok();
}

std::vector<std::string> IntrinsicNames(LensModel lens) {
  std::vector<std::string> names = {"fx", "fy", "cx", "cy"};
  switch (lens) {
    case LensModel::kPinhole5: names.insert(names.end(), {"k1", "k2", "p1", "p2", "k3"}); break;
    case LensModel::kPinhole8:
      names.insert(names.end(), {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"});
      break;
    case LensModel::kFisheye: names.insert(names.end(), {"k1", "k2", "k3", "k4"}); break;
  }
  return names;
}

double MonoCalibration::StdDev(const std::string& name) const {
  for (const ParameterEstimate& p : intrinsics) {
    if (p.name == name) return p.std_dev;
  }
  return std::nan("");
}

double RmsOf(const std::vector<Eigen::Vector2d>& residuals, const std::vector<char>& mask) {
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < residuals.size(); ++i) {
    if (!mask.empty() && !mask[i]) continue;
    if (!residuals[i].allFinite()) continue;
    sum += residuals[i].squaredNorm();
    ++n;
  }
  return n == 0 ? std::nan("") : std::sqrt(sum / n);
}

std::vector<Eigen::Vector2d> ReprojectionResiduals(const CameraModel& camera, const Rigid3& camera_from_board,
                                                   const BoardObservation& view) {
  std::vector<Eigen::Vector2d> residuals;
  residuals.reserve(view.corners_px.size());
  for (size_t i = 0; i < view.corners_px.size(); ++i) {
    residuals.push_back(view.corners_px[i] - camera.Project(camera_from_board * view.board_points[i]));
  }
  return residuals;
}

Expected<Rigid3> EstimateBoardPose(const CameraModel& camera, const BoardObservation& view) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(view.Validate());
  std::vector<cv::Point2f> normalized;
  std::vector<cv::Point3f> board = BoardPointsCv(view);
  bool planar = true;
  for (const Eigen::Vector2d& p : view.corners_px) {
    const Eigen::Vector2d n = camera.Undistort({(p.x() - camera.cx) / camera.fx, (p.y() - camera.cy) / camera.fy});
    normalized.emplace_back(static_cast<float>(n.x()), static_cast<float>(n.y()));
  }
  for (const Eigen::Vector3d& p : view.board_points) planar = planar && std::abs(p.z()) < 1e-9;
  cv::Mat rvec;
  cv::Mat tvec;
  try {
    if (!cv::solvePnP(board, normalized, cv::Matx33d::eye(), cv::noArray(), rvec, tvec, false,
                      planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_ITERATIVE)) {
      return MakeError(ErrorCode::kFailedPrecondition, "no board pose found for view '" + view.name + "'");
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "no board pose found for view '" + view.name + "': " + e.what());
  }
  MonoBundleState state;
  state.lens = camera.lens;
  state.intrinsics = internal::ToIntrinsicsBlock(camera);
  internal::PoseBlock pose{};
  for (int i = 0; i < 3; ++i) {
    pose[static_cast<size_t>(i)] = rvec.at<double>(i);
    pose[static_cast<size_t>(i + 3)] = tvec.at<double>(i);
  }
  if (!(pose[5] > 0)) return MakeError(ErrorCode::kFailedPrecondition, "board of view '" + view.name + "' is behind the camera");
  state.poses = {pose};
  BundleSettings settings;
  settings.fix_intrinsics = true;
  settings.num_threads = 1;
  settings.max_iterations = 50;
  const std::vector<BoardObservation> one = {view};
  auto outcome = internal::SolveMonoBundle(one, CornerSelection::All(one), settings, &state);
  if (!outcome.ok()) return outcome.error();
  return internal::FromPoseBlock(state.poses[0].data());
}

namespace {

constexpr double kRayleighMedian = 1.1774100225154747;  // median of |N(0, I2)|, sqrt(2 ln 2)

// A view that cannot help any solve: geometry checks before the first estimate.
std::string GeometryProblem(const BoardObservation& view, LensModel lens) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : view.corners_px) mean += p;
  mean /= static_cast<double>(view.corners_px.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& p : view.corners_px) scatter += (p - mean) * (p - mean).transpose();
  // Closed-form eigenvalues of the symmetric 2x2 scatter (ascending).
  const double half_trace = 0.5 * (scatter(0, 0) + scatter(1, 1));
  const double spread = std::hypot(0.5 * (scatter(0, 0) - scatter(1, 1)), scatter(0, 1));
  const Eigen::Vector2d eigen(half_trace - spread, half_trace + spread);
  if (eigen(1) <= 0 || std::sqrt(std::max(0.0, eigen(0)) / eigen(1)) < 0.03) {
    return "its corners are (nearly) on one line: the board is seen edge-on";
  }
  // The corners must be a projected grid: a homography fits them up to lens distortion.
  try {
    std::vector<cv::Point2f> plane;
    for (const Eigen::Vector3d& p : view.board_points) {
      plane.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    const std::vector<cv::Point2f> corners = CornersCv(view);
    const cv::Mat h = cv::findHomography(plane, corners, 0);
    if (h.empty()) return "its corners do not form a projected grid (no homography fits them)";
    std::vector<cv::Point2f> mapped;
    cv::perspectiveTransform(plane, mapped, h);
    double sum = 0.0;
    for (size_t i = 0; i < mapped.size(); ++i) sum += std::pow(cv::norm(mapped[i] - corners[i]), 2);
    const double rms = std::sqrt(sum / static_cast<double>(mapped.size()));
    const double extent = std::sqrt(eigen(1) / static_cast<double>(view.corners_px.size()));
    const double allowed = std::max(5.0, (lens == LensModel::kFisheye ? 0.15 : 0.06) * extent);
    if (rms > allowed) {
      return "its corners do not form a projected grid (homography RMS " + std::to_string(rms).substr(0, 5) +
             " px): a mis-ordered or partial detection";
    }
  } catch (const cv::Exception&) {
    return "its corners do not form a projected grid";
  }
  return {};
}

struct InitialEstimate {
  MonoBundleState state;
  double rms = 0.0;
  std::string method;
};

// OpenCV's estimate on a subset of the views; poses are indexed like `subset`.
Expected<InitialEstimate> OpenCvEstimate(const std::vector<BoardObservation>& views, const std::vector<int>& subset,
                                         LensModel lens) {
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (int i : subset) {
    object_points.push_back(BoardPointsCv(views[static_cast<size_t>(i)]));
    image_points.push_back(CornersCv(views[static_cast<size_t>(i)]));
  }
  const cv::Size size = views[static_cast<size_t>(subset[0])].image_size;
  InitialEstimate estimate;
  estimate.state.lens = lens;
  std::vector<cv::Mat> rvecs;
  std::vector<cv::Mat> tvecs;
  cv::Mat k;
  cv::Mat d;
  bool done = false;
  if (lens == LensModel::kFisheye) {
    try {
      cv::Matx33d kf;
      cv::Vec4d df;
      const int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      estimate.rms = cv::fisheye::calibrate(object_points, image_points, size, kf, df, rvecs, tvecs, flags,
                                            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 20, 1e-6));
      k = cv::Mat(kf);
      d = cv::Mat(df).t();
      estimate.method = "cv::fisheye::calibrate";
      done = std::isfinite(estimate.rms);
    } catch (const cv::Exception&) {
      done = false;
    }
    if (!done) {
      // cv::fisheye::calibrate is brittle on some view sets; start from a distortion-free
      // pinhole instead and let the bundle adjustment find the fisheye coefficients.
      rvecs.clear();
      tvecs.clear();
      try {
        const int flags = cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
        cv::Mat d5 = cv::Mat::zeros(1, 5, CV_64F);
        estimate.rms = cv::calibrateCamera(object_points, image_points, size, k, d5, rvecs, tvecs, flags);
      } catch (const cv::Exception& e) {
        return MakeError(ErrorCode::kFailedPrecondition,
                         std::string("no initial estimate from these views: ") + e.what());
      }
      d = cv::Mat::zeros(1, 4, CV_64F);
      estimate.method = "cv::calibrateCamera (distortion-free start, cv::fisheye::calibrate failed)";
    }
  } else {
    try {
      // The rational model starts from the 5-term fit with k4 = k5 = k6 = 0: OpenCV's own
      // rational fit drifts along the model's near-degenerate directions (k1 ~ k4 ...).
      // A start for the bundle adjustment, not the answer: OpenCV's own Levenberg-Marquardt is
      // most of the solve's time, and the Ceres solve converges to the same optimum from a
      // partly converged start.
      estimate.rms = cv::calibrateCamera(object_points, image_points, size, k, d, rvecs, tvecs, 0,
                                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 10, 1e-6));
    } catch (const cv::Exception& e) {
      return MakeError(ErrorCode::kFailedPrecondition,
                       std::string("no initial estimate from these views: ") + e.what());
    }
    estimate.method = lens == LensModel::kPinhole8 ? "cv::calibrateCamera (5-term start)" : "cv::calibrateCamera";
  }
  k.convertTo(k, CV_64F);
  d.convertTo(d, CV_64F);
  d = d.reshape(1, 1);
  estimate.state.intrinsics = {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2)};
  const int n = DistortionCount(lens);
  for (int i = 0; i < n; ++i) estimate.state.intrinsics.push_back(i < d.cols ? d.at<double>(0, i) : 0.0);
  for (size_t v = 0; v < subset.size(); ++v) {
    internal::PoseBlock pose{};
    cv::Mat r;
    cv::Mat t;
    rvecs[v].convertTo(r, CV_64F);
    tvecs[v].convertTo(t, CV_64F);
    for (int i = 0; i < 3; ++i) {
      pose[static_cast<size_t>(i)] = r.at<double>(i);
      pose[static_cast<size_t>(i + 3)] = t.at<double>(i);
    }
    estimate.state.poses.push_back(pose);
  }
  for (double value : estimate.state.intrinsics) {
    if (!std::isfinite(value)) return MakeError(ErrorCode::kFailedPrecondition, "OpenCV's initial estimate is not finite");
  }
  return estimate;
}

std::string Fmt(double v, int decimals = 2) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

}  // namespace

Expected<MonoCalibration> CalibrateMono(const std::vector<BoardObservation>& views, const SolveOptions& options,
                                        const Progress& progress) {
  const Stopwatch timer;
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (views.empty()) return MakeError(ErrorCode::kInvalidArgument, "calibration got no views");
  MonoCalibration result;
  const cv::Size size = views[0].image_size;
  std::vector<int> usable;
  for (size_t i = 0; i < views.size(); ++i) {
    const BoardObservation& view = views[i];
    const Status valid = view.Validate();
    std::string reason;
    if (!valid.ok()) {
      reason = valid.error().message;
    } else if (view.image_size != size) {
      reason = "its image is " + std::to_string(view.image_size.width) + "x" + std::to_string(view.image_size.height) +
               ", the first view's " + std::to_string(size.width) + "x" + std::to_string(size.height);
    } else if (view.corners_px.size() < 6) {
      reason = "it has fewer than 6 corners";
    } else {
      reason = GeometryProblem(view, options.lens);
    }
    if (reason.empty()) {
      usable.push_back(static_cast<int>(i));
    } else {
      result.rejected_views.push_back({static_cast<int>(i), view.name, reason});
    }
  }
  if (usable.size() < 3) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "calibration needs at least 3 usable views, got " + std::to_string(usable.size()) + " of " +
                         std::to_string(views.size()));
  }
  progress.Report(0.02, "initial estimate (OpenCV)");

  // Initial estimate. A grossly inconsistent view (wrong corner order, another board) spoils
  // OpenCV's closed-form start, so views far worse than the rest are set aside for the start
  // and come back, posed under the start's intrinsics, for the robust bundle adjustment.
  auto first = OpenCvEstimate(views, usable, options.lens);
  if (!first.ok()) return first.error();
  InitialEstimate initial = std::move(first).value();
  MonoBundleState state;
  state.lens = options.lens;
  state.intrinsics = initial.state.intrinsics;
  state.poses.assign(views.size(), internal::PoseBlock{});
  for (size_t s = 0; s < usable.size(); ++s) state.poses[static_cast<size_t>(usable[s])] = initial.state.poses[s];
  {
    std::vector<double> view_rms;
    for (int v : usable) view_rms.push_back(RmsOf(internal::ViewResiduals(views[static_cast<size_t>(v)], state, v)));
    const double median = Median(view_rms);
    std::vector<int> good;
    for (size_t s = 0; s < usable.size(); ++s) {
      if (view_rms[s] <= std::max(3.0, 5.0 * median)) good.push_back(usable[s]);
    }
    if (good.size() < usable.size() && good.size() >= 3) {
      auto again = OpenCvEstimate(views, good, options.lens);
      if (again.ok()) {
        initial = std::move(again).value();
        state.intrinsics = initial.state.intrinsics;
        for (size_t s = 0; s < good.size(); ++s) state.poses[static_cast<size_t>(good[s])] = initial.state.poses[s];
        const CameraModel camera = internal::CameraOf(state, size);
        for (int v : usable) {
          if (std::find(good.begin(), good.end(), v) != good.end()) continue;
          auto pose = EstimateBoardPose(camera, views[static_cast<size_t>(v)]);
          if (pose.ok()) state.poses[static_cast<size_t>(v)] = internal::ToPoseBlock(*pose);
        }
      }
    }
  }
  if (options.lens == LensModel::kPinhole8 && options.rational_prior_sigma > 0) {
    // Pixel-scaled so the prior's information adds to the corners' as the sigma says.
    state.rational_prior_weight = std::max(0.05, initial.rms / std::sqrt(2.0)) / options.rational_prior_sigma;
  }
  result.initial_rms_px = initial.rms;
  result.initial_method = initial.method;
  if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "calibration cancelled");

  CornerSelection selection = CornerSelection::All(views);
  for (size_t v = 0; v < views.size(); ++v) {
    selection.active[v] = std::find(usable.begin(), usable.end(), static_cast<int>(v)) != usable.end();
  }

  // Robust rounds: solve, measure every corner's error, keep those within k robust sigmas.
  int iterations = 0;
  const int rounds = std::max(1, options.max_outlier_rounds);
  for (int round = 0; round < rounds; ++round) {
    BundleSettings settings;
    settings.loss = options.loss;
    settings.loss_scale_px = options.loss_scale_px;
    settings.max_iterations = options.max_iterations;
    settings.num_threads = options.num_threads;
    settings.progress = &progress;
    settings.progress_from = 0.1 + 0.7 * round / rounds;
    settings.progress_to = 0.1 + 0.7 * (round + 1) / rounds;
    settings.stage = "bundle adjustment, round " + std::to_string(round + 1);
    auto outcome = internal::SolveMonoBundle(views, selection, settings, &state);
    if (!outcome.ok()) return outcome.error();
    if (outcome->cancelled) return MakeError(ErrorCode::kCancelled, "calibration cancelled");
    iterations += outcome->iterations;
    result.outlier_rounds = round + 1;
    if (options.max_outlier_rounds == 0) break;

    std::vector<std::vector<Eigen::Vector2d>> residuals(views.size());
    std::vector<double> norms;
    for (size_t v = 0; v < views.size(); ++v) {
      if (!selection.active[v]) continue;
      residuals[v] = internal::ViewResiduals(views[v], state, static_cast<int>(v));
      for (const Eigen::Vector2d& r : residuals[v]) norms.push_back(r.allFinite() ? r.norm() : 1e9);
    }
    const double sigma = Median(norms) / kRayleighMedian;
    const double threshold = std::max(options.min_outlier_threshold_px, options.outlier_sigmas * sigma);
    bool changed = false;
    for (size_t v = 0; v < views.size(); ++v) {
      if (!selection.active[v]) continue;
      int kept = 0;
      for (size_t c = 0; c < residuals[v].size(); ++c) {
        const Eigen::Vector2d& r = residuals[v][c];
        const char keep = r.allFinite() && r.norm() <= threshold;
        changed = changed || keep != selection.masks[v][c];
        selection.masks[v][c] = keep;
        kept += keep;
      }
      const double fraction = static_cast<double>(kept) / static_cast<double>(residuals[v].size());
      if (fraction < options.min_view_inlier_fraction) {
        selection.active[v] = 0;
        changed = true;
        result.rejected_views.push_back(
            {static_cast<int>(v), views[v].name,
             std::to_string(residuals[v].size() - static_cast<size_t>(kept)) + " of " +
                 std::to_string(residuals[v].size()) + " corners disagree with the other views (RMS " +
                 Fmt(RmsOf(residuals[v])) + " px): a wrong detection or a moving board"});
      }
    }
    if (selection.ActiveViewCount() < 3) {
      return MakeError(ErrorCode::kFailedPrecondition,
                       "fewer than 3 views agree with each other; check the board size and the images");
    }
    if (!changed) break;
  }

  // Final least-squares solve on the inliers: the estimate and its covariance are then the
  // textbook ones, so the standard deviations mean what they say.
  BundleSettings final_settings;
  final_settings.loss = RobustLoss::kNone;
  final_settings.max_iterations = options.max_iterations;
  final_settings.num_threads = options.num_threads;
  final_settings.progress = &progress;
  final_settings.progress_from = 0.8;
  final_settings.progress_to = 0.9;
  final_settings.stage = "final solve";
  auto final_outcome = internal::SolveMonoBundle(views, selection, final_settings, &state);
  if (!final_outcome.ok()) return final_outcome.error();
  if (final_outcome->cancelled) return MakeError(ErrorCode::kCancelled, "calibration cancelled");
  iterations += final_outcome->iterations;
  result.ceres_iterations = iterations;

  result.camera = internal::CameraOf(state, size);
  const std::vector<std::string> names = IntrinsicNames(options.lens);
  const int n_intrinsics = static_cast<int>(names.size());
  const int n_inliers = selection.CornerCount();
  // The prior adds residuals as well as information; count them with the corners.
  const int n_prior = state.rational_prior_weight > 0 ? 3 : 0;
  const int n_params = n_intrinsics + 6 * selection.ActiveViewCount() - n_prior;
  const int dof = 2 * n_inliers - n_params;
  result.residual_sigma_px = dof > 0 ? std::sqrt(2.0 * final_outcome->final_cost / dof) : std::nan("");

  if (options.compute_covariance) {
    progress.Report(0.9, "covariance");
    auto covariance = internal::MonoBundleCovariance(views, selection, state, options.num_threads);
    if (covariance.ok() && dof > 0) {
      result.covariance = *covariance * (result.residual_sigma_px * result.residual_sigma_px);
    } else if (!covariance.ok()) {
      result.covariance_note = covariance.error().message;
    } else {
      result.covariance_note = "too few corners for the number of parameters";
    }
  } else {
    result.covariance_note = "not computed";
  }
  for (int i = 0; i < n_intrinsics; ++i) {
    ParameterEstimate p;
    p.name = names[static_cast<size_t>(i)];
    p.value = state.intrinsics[static_cast<size_t>(i)];
    if (result.covariance.size() > 0) p.std_dev = std::sqrt(std::max(0.0, result.covariance(i, i)));
    result.intrinsics.push_back(p);
  }

  double sum_inliers = 0.0;
  double sum_all = 0.0;
  int n_all = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!selection.active[v]) continue;
    ViewResidual vr;
    vr.input_index = static_cast<int>(v);
    vr.name = views[v].name;
    vr.camera_from_board = internal::FromPoseBlock(state.poses[v].data());
    vr.residuals_px = internal::ViewResiduals(views[v], state, static_cast<int>(v));
    vr.inlier = selection.masks[v];
    vr.corner_count = static_cast<int>(vr.residuals_px.size());
    for (size_t c = 0; c < vr.residuals_px.size(); ++c) {
      const double e2 = vr.residuals_px[c].allFinite() ? vr.residuals_px[c].squaredNorm() : 0.0;
      sum_all += e2;
      ++n_all;
      if (vr.inlier[c]) {
        sum_inliers += e2;
        ++vr.inlier_count;
        vr.max_px = std::max(vr.max_px, std::sqrt(e2));
      }
    }
    vr.rms_px = RmsOf(vr.residuals_px, vr.inlier);
    result.views.push_back(std::move(vr));
  }
  result.corners_used = n_inliers;
  result.corners_rejected = n_all - n_inliers;
  result.rms_px = std::sqrt(sum_inliers / std::max(1, n_inliers));
  result.rms_all_px = std::sqrt(sum_all / std::max(1, n_all));
  std::sort(result.rejected_views.begin(), result.rejected_views.end(),
            [](const RejectedView& a, const RejectedView& b) { return a.input_index < b.input_index; });
  result.solve_ms = timer.ElapsedMs();
  progress.Report(1.0, "done");
  return result;
}

}  // namespace anthesis::calibration
