#include "calibration/internal/eigen_gcc12_workaround.h"  // first: silences GCC 12 false positives
#include "calibration/stereo_calibration.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <ceres/covariance.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <opencv2/calib3d.hpp>

#include "calibration/base/timing.h"
#include "calibration/internal/ceres_costs.h"
#include "calibration/internal/mono_bundle.h"
#include "calibration/internal/pose_params.h"

namespace anthesis::calibration {

using internal::PoseBlock;

namespace {

constexpr double kRayleighMedian = 1.1774100225154747;

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.at<double>(i, j) = m(i, j);
  }
  return out;
}

Eigen::Matrix3d ToEigen3(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  Eigen::Matrix3d out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out(i, j) = d.at<double>(i, j);
  }
  return out;
}

// Everything the joint problem optimises, indexed by pair.
struct StereoState {
  LensModel lens = LensModel::kPinhole5;
  std::vector<double> left;
  std::vector<double> right;
  std::vector<PoseBlock> left_from_board;  // per pair
  PoseBlock right_from_left{};
  double prior_weight = 0.0;
};

struct StereoSelection {
  std::vector<std::vector<char>> left_masks;   // per pair, empty when the left camera did not see it
  std::vector<std::vector<char>> right_masks;
  std::vector<char> active;                    // pair has a pose block in the problem
};

void BuildStereoProblem(const std::vector<StereoPair>& pairs, const StereoSelection& sel, RobustLoss loss,
                        double scale, StereoState* state, ceres::Problem* problem) {
  internal::DispatchLens(state->lens, [&](auto tag) {
    constexpr LensModel kLens = decltype(tag)::value;
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (!sel.active[i]) continue;
      if (pairs[i].left && !sel.left_masks[i].empty()) {
        const BoardObservation& v = *pairs[i].left;
        for (size_t c = 0; c < v.corners_px.size(); ++c) {
          if (!sel.left_masks[i][c]) continue;
          problem->AddResidualBlock(internal::BoardCornerCost<kLens>::Create(v.corners_px[c], v.board_points[c]),
                                    internal::MakeLoss(loss, scale), state->left.data(), state->left_from_board[i].data());
        }
      }
      if (pairs[i].right && !sel.right_masks[i].empty()) {
        const BoardObservation& v = *pairs[i].right;
        for (size_t c = 0; c < v.corners_px.size(); ++c) {
          if (!sel.right_masks[i][c]) continue;
          problem->AddResidualBlock(internal::ChainedCornerCost<kLens>::Create(v.corners_px[c], v.board_points[c]),
                                    internal::MakeLoss(loss, scale), state->right.data(),
                                    state->left_from_board[i].data(), state->right_from_left.data());
        }
      }
    }
    if constexpr (kLens == LensModel::kPinhole8) {
      if (state->prior_weight > 0) {
        for (double* block : {state->left.data(), state->right.data()}) {
          for (int index : {9, 10, 11}) {
            problem->AddResidualBlock(
                internal::IntrinsicPriorCost<internal::kIntrinsicCount<kLens>>::Create(index, state->prior_weight),
                nullptr, block);
          }
        }
      }
    }
  });
}

Expected<double> SolveStereo(const std::vector<StereoPair>& pairs, const StereoSelection& sel, RobustLoss loss,
                             const SolveOptions& options, const Progress& progress, double from, double to,
                             StereoState* state) {
  ceres::Problem problem;
  BuildStereoProblem(pairs, sel, loss, options.loss_scale_px, state, &problem);
  ceres::Solver::Options solver = internal::SolverOptions(options.max_iterations, options.num_threads);
  internal::ProgressIterationCallback callback(&progress, from, to, "joint stereo refinement", options.max_iterations);
  solver.callbacks.push_back(&callback);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (summary.termination_type == ceres::USER_FAILURE) {
    return MakeError(ErrorCode::kCancelled, "stereo calibration cancelled");
  }
  if (!summary.IsSolutionUsable()) return MakeError(ErrorCode::kInternal, "joint stereo refinement failed: " + summary.message);
  return summary.final_cost;
}

template <LensModel kLens>
std::vector<Eigen::Vector2d> RightResiduals(const BoardObservation& v, const StereoState& s, size_t pair) {
  std::vector<Eigen::Vector2d> out;
  for (size_t c = 0; c < v.corners_px.size(); ++c) {
    const internal::ChainedCornerCost<kLens> cost(v.corners_px[c], v.board_points[c]);
    double r[2];
    out.emplace_back(cost(s.right.data(), s.left_from_board[pair].data(), s.right_from_left.data(), r)
                         ? Eigen::Vector2d(r[0], r[1])
                         : Eigen::Vector2d(1e9, 1e9));
  }
  return out;
}

std::vector<Eigen::Vector2d> Residuals(const StereoPair& p, const StereoState& s, size_t pair, bool right_side) {
  if (!right_side) {
    internal::MonoBundleState mono;
    mono.lens = s.lens;
    mono.intrinsics = s.left;
    mono.poses = {s.left_from_board[pair]};
    return internal::ViewResiduals(*p.left, mono, 0);
  }
  return internal::DispatchLens(s.lens, [&](auto tag) { return RightResiduals<decltype(tag)::value>(*p.right, s, pair); });
}

Rigid3 AveragePose(const std::vector<Rigid3>& poses) {
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  const Eigen::Quaterniond first = poses.front().rotation;
  for (const Rigid3& p : poses) {
    Eigen::Quaterniond q = p.rotation;
    if (q.dot(first) < 0) q.coeffs() *= -1;
    q_sum += q.coeffs();
    t_sum += p.translation;
  }
  Eigen::Quaterniond q;
  q.coeffs() = q_sum.normalized();
  return Rigid3(q, t_sum / static_cast<double>(poses.size()));
}

}  // namespace

Eigen::Vector2d RectifyPixel(const CameraModel& camera, const cv::Mat& r, const cv::Mat& p, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d n = camera.Undistort({(pixel.x() - camera.cx) / camera.fx, (pixel.y() - camera.cy) / camera.fy});
  const Eigen::Vector3d ray = ToEigen3(r) * Eigen::Vector3d(n.x(), n.y(), 1.0);
  const double x = ray.x() / ray.z();
  const double y = ray.y() / ray.z();
  return {p.at<double>(0, 0) * x + p.at<double>(0, 2), p.at<double>(1, 1) * y + p.at<double>(1, 2)};
}

Expected<Rectification> ComputeRectification(const CameraModel& left, const CameraModel& right,
                                             const Rigid3& right_from_left, double alpha) {
  ANTHESIS_RETURN_IF_ERROR(left.Validate());
  ANTHESIS_RETURN_IF_ERROR(right.Validate());
  if (left.width != right.width || left.height != right.height) {
    return MakeError(ErrorCode::kInvalidArgument, "stereo rectification needs two cameras of the same image size");
  }
  if (left.lens != right.lens) return MakeError(ErrorCode::kInvalidArgument, "stereo cameras must share a lens model");
  const cv::Mat r = ToCv(right_from_left.RotationMatrix());
  const cv::Mat t = (cv::Mat_<double>(3, 1) << right_from_left.translation.x(), right_from_left.translation.y(),
                     right_from_left.translation.z());
  Rectification out;
  const cv::Size size(left.width, left.height);
  try {
    if (left.lens == LensModel::kFisheye) {
      cv::fisheye::stereoRectify(cv::Mat(left.K()), left.DistortionMat(), cv::Mat(right.K()), right.DistortionMat(), size, r, t,
                                 out.r1, out.r2, out.p1, out.p2, out.q, cv::CALIB_ZERO_DISPARITY, size, 0.0, 1.0);
    } else {
      cv::stereoRectify(cv::Mat(left.K()), left.DistortionMat(), cv::Mat(right.K()), right.DistortionMat(), size, r, t, out.r1,
                        out.r2, out.p1, out.p2, out.q, cv::CALIB_ZERO_DISPARITY, alpha);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kFailedPrecondition, std::string("stereo rectification failed: ") + e.what());
  }
  for (cv::Mat* m : {&out.r1, &out.r2, &out.p1, &out.p2, &out.q}) m->convertTo(*m, CV_64F);
  return out;
}

Expected<RectificationMaps> ComputeRectificationMaps(const CameraModel& left, const CameraModel& right,
                                                     const Rectification& rect) {
  ANTHESIS_RETURN_IF_ERROR(left.Validate());
  ANTHESIS_RETURN_IF_ERROR(right.Validate());
  RectificationMaps maps;
  const cv::Size size(left.width, left.height);
  try {
    if (left.lens == LensModel::kFisheye) {
      cv::fisheye::initUndistortRectifyMap(cv::Mat(left.K()), left.DistortionMat(), rect.r1, rect.p1, size, CV_32FC1,
                                           maps.left_x, maps.left_y);
      cv::fisheye::initUndistortRectifyMap(cv::Mat(right.K()), right.DistortionMat(), rect.r2, rect.p2, size, CV_32FC1,
                                           maps.right_x, maps.right_y);
    } else {
      cv::initUndistortRectifyMap(cv::Mat(left.K()), left.DistortionMat(), rect.r1, rect.p1, size, CV_32FC1, maps.left_x,
                                  maps.left_y);
      cv::initUndistortRectifyMap(cv::Mat(right.K()), right.DistortionMat(), rect.r2, rect.p2, size, CV_32FC1, maps.right_x,
                                  maps.right_y);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kFailedPrecondition, std::string("rectification maps failed: ") + e.what());
  }
  return maps;
}

EpipolarStats MeasureEpipolarError(const CameraModel& left, const CameraModel& right, const Rectification& rect,
                                   const std::vector<StereoPair>& pairs) {
  std::vector<double> errors;
  for (const StereoPair& p : pairs) {
    if (!p.left || !p.right || p.left->corners_px.size() != p.right->corners_px.size()) continue;
    for (size_t c = 0; c < p.left->corners_px.size(); ++c) {
      const Eigen::Vector2d a = RectifyPixel(left, rect.r1, rect.p1, p.left->corners_px[c]);
      const Eigen::Vector2d b = RectifyPixel(right, rect.r2, rect.p2, p.right->corners_px[c]);
      const double e = std::abs(a.y() - b.y());
      if (std::isfinite(e)) errors.push_back(e);
    }
  }
  EpipolarStats stats;
  stats.points = static_cast<int>(errors.size());
  if (errors.empty()) return stats;
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
    stats.max_px = std::max(stats.max_px, e);
  }
  stats.mean_px = sum / errors.size();
  stats.rms_px = std::sqrt(sum_sq / errors.size());
  stats.median_px = Quantile(errors, 0.5);
  stats.p95_px = Quantile(errors, 0.95);
  return stats;
}

Expected<StereoCalibration> CalibrateStereo(const std::vector<StereoPair>& pairs, const SolveOptions& options,
                                            const Progress& progress) {
  const Stopwatch timer;
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  internal::QuietCeresLogging();
  std::vector<BoardObservation> left_views;
  std::vector<BoardObservation> right_views;
  std::vector<int> left_pair;
  std::vector<int> right_pair;
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (pairs[i].left) {
      left_views.push_back(*pairs[i].left);
      left_pair.push_back(static_cast<int>(i));
    }
    if (pairs[i].right) {
      right_views.push_back(*pairs[i].right);
      right_pair.push_back(static_cast<int>(i));
    }
  }
  if (left_views.size() < 3 || right_views.size() < 3) {
    return MakeError(ErrorCode::kFailedPrecondition, "stereo calibration needs at least 3 views per camera, got " +
                                                         std::to_string(left_views.size()) + " left and " +
                                                         std::to_string(right_views.size()) + " right");
  }
  const auto sub = [&](double from, double to) { return progress.Sub(from, to); };
  StereoCalibration result;
  {
    auto left = CalibrateMono(left_views, options, sub(0.0, 0.3));
    if (!left.ok()) return MakeError(left.error().code, "left camera: " + left.error().message);
    result.left_alone = std::move(left).value();
  }
  if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "stereo calibration cancelled");
  {
    auto right = CalibrateMono(right_views, options, sub(0.3, 0.6));
    if (!right.ok()) return MakeError(right.error().code, "right camera: " + right.error().message);
    result.right_alone = std::move(right).value();
  }
  if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "stereo calibration cancelled");
  if (result.left_alone.camera.width != result.right_alone.camera.width ||
      result.left_alone.camera.height != result.right_alone.camera.height) {
    return MakeError(ErrorCode::kInvalidArgument, "the left and right images differ in size");
  }

  // Map each camera's used views back to pairs.
  const size_t n = pairs.size();
  StereoSelection sel;
  sel.left_masks.assign(n, {});
  sel.right_masks.assign(n, {});
  sel.active.assign(n, 0);
  std::vector<std::optional<Rigid3>> left_pose(n);
  std::vector<std::optional<Rigid3>> right_pose(n);
  for (const ViewResidual& v : result.left_alone.views) {
    const auto p = static_cast<size_t>(left_pair[static_cast<size_t>(v.input_index)]);
    sel.left_masks[p] = v.inlier;
    left_pose[p] = v.camera_from_board;
  }
  for (const ViewResidual& v : result.right_alone.views) {
    const auto p = static_cast<size_t>(right_pair[static_cast<size_t>(v.input_index)]);
    sel.right_masks[p] = v.inlier;
    right_pose[p] = v.camera_from_board;
  }
  for (const RejectedView& r : result.left_alone.rejected_views) {
    const int p = left_pair[static_cast<size_t>(r.input_index)];
    result.rejected_pairs.push_back({p, pairs[static_cast<size_t>(p)].name, "left: " + r.reason});
  }
  for (const RejectedView& r : result.right_alone.rejected_views) {
    const int p = right_pair[static_cast<size_t>(r.input_index)];
    result.rejected_pairs.push_back({p, pairs[static_cast<size_t>(p)].name, "right: " + r.reason});
  }
  std::vector<size_t> both;
  for (size_t i = 0; i < n; ++i) {
    if (left_pose[i] && right_pose[i]) both.push_back(i);
  }
  if (both.size() < 3) {
    return MakeError(ErrorCode::kFailedPrecondition, "stereo calibration needs at least 3 pairs where both cameras see the board, got " +
                                                         std::to_string(both.size()));
  }

  // Initial relative pose: OpenCV's stereoCalibrate with the cameras fixed; the average of the
  // per-pair relative poses if it fails.
  const CameraModel& lc = result.left_alone.camera;
  const CameraModel& rc = result.right_alone.camera;
  Rigid3 right_from_left;
  bool have_start = false;
  try {
    std::vector<std::vector<cv::Point3f>> object_points;
    std::vector<std::vector<cv::Point2f>> left_points;
    std::vector<std::vector<cv::Point2f>> right_points;
    for (size_t i : both) {
      object_points.push_back(BoardPointsCv(*pairs[i].left));
      left_points.push_back(CornersCv(*pairs[i].left));
      right_points.push_back(CornersCv(*pairs[i].right));
    }
    cv::Mat k1(lc.K());
    cv::Mat k2(rc.K());
    cv::Mat d1 = lc.DistortionMat();
    cv::Mat d2 = rc.DistortionMat();
    cv::Mat r;
    cv::Mat t;
    const cv::Size size(lc.width, lc.height);
    if (options.lens == LensModel::kFisheye) {
      result.opencv_rms_px = cv::fisheye::stereoCalibrate(object_points, left_points, right_points, k1, d1, k2, d2, size, r, t,
                                                          cv::fisheye::CALIB_FIX_INTRINSIC);
    } else {
      cv::Mat e;
      cv::Mat f;
      result.opencv_rms_px =
          cv::stereoCalibrate(object_points, left_points, right_points, k1, d1, k2, d2, size, r, t, e, f, cv::CALIB_FIX_INTRINSIC);
    }
    t.convertTo(t, CV_64F);
    right_from_left = Rigid3(ToEigen3(r), Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
    have_start = std::isfinite(result.opencv_rms_px) && right_from_left.translation.allFinite();
  } catch (const cv::Exception&) {
    have_start = false;
  }
  if (!have_start) {
    std::vector<Rigid3> relative;
    for (size_t i : both) relative.push_back(*right_pose[i] * left_pose[i]->Inverse());
    right_from_left = AveragePose(relative);
    result.opencv_rms_px = std::nan("");
  }

  StereoState state;
  state.lens = options.lens;
  state.left = internal::ToIntrinsicsBlock(lc);
  state.right = internal::ToIntrinsicsBlock(rc);
  state.right_from_left = internal::ToPoseBlock(right_from_left);
  if (options.lens == LensModel::kPinhole8 && options.rational_prior_sigma > 0) {
    state.prior_weight = std::max(0.05, result.left_alone.residual_sigma_px) / options.rational_prior_sigma;
  }
  state.left_from_board.assign(n, PoseBlock{});
  for (size_t i = 0; i < n; ++i) {
    if (left_pose[i]) {
      state.left_from_board[i] = internal::ToPoseBlock(*left_pose[i]);
      sel.active[i] = 1;
    } else if (right_pose[i]) {
      state.left_from_board[i] = internal::ToPoseBlock(right_from_left.Inverse() * *right_pose[i]);
      sel.active[i] = 1;
    }
  }

  // Robust joint solve, one more round of corner rejection, then least squares on the inliers.
  auto robust = SolveStereo(pairs, sel, options.loss, options, progress, 0.6, 0.75, &state);
  if (!robust.ok()) return robust.error();
  {
    std::vector<double> norms;
    std::vector<std::vector<Eigen::Vector2d>> lres(n);
    std::vector<std::vector<Eigen::Vector2d>> rres(n);
    for (size_t i = 0; i < n; ++i) {
      if (!sel.active[i]) continue;
      if (!sel.left_masks[i].empty()) lres[i] = Residuals(pairs[i], state, i, false);
      if (!sel.right_masks[i].empty()) rres[i] = Residuals(pairs[i], state, i, true);
      for (const auto* set : {&lres[i], &rres[i]}) {
        for (const Eigen::Vector2d& r : *set) norms.push_back(r.norm());
      }
    }
    const double threshold = std::max(options.min_outlier_threshold_px, options.outlier_sigmas * Median(norms) / kRayleighMedian);
    for (size_t i = 0; i < n; ++i) {
      for (size_t c = 0; c < lres[i].size(); ++c) sel.left_masks[i][c] = lres[i][c].norm() <= threshold;
      for (size_t c = 0; c < rres[i].size(); ++c) sel.right_masks[i][c] = rres[i][c].norm() <= threshold;
    }
  }
  auto final_cost = SolveStereo(pairs, sel, RobustLoss::kNone, options, progress, 0.75, 0.9, &state);
  if (!final_cost.ok()) return final_cost.error();
  if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "stereo calibration cancelled");

  // Residual statistics and noise estimate.
  double sum_sq = 0.0;
  int count = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!sel.active[i]) continue;
    PairResidual pr;
    pr.input_index = static_cast<int>(i);
    pr.name = pairs[i].name;
    if (!sel.left_masks[i].empty()) {
      const auto r = Residuals(pairs[i], state, i, false);
      pr.left_rms_px = RmsOf(r, sel.left_masks[i]);
      for (size_t c = 0; c < r.size(); ++c) {
        if (sel.left_masks[i][c]) {
          sum_sq += r[c].squaredNorm();
          ++count;
        }
      }
    }
    if (!sel.right_masks[i].empty()) {
      const auto r = Residuals(pairs[i], state, i, true);
      pr.right_rms_px = RmsOf(r, sel.right_masks[i]);
      for (size_t c = 0; c < r.size(); ++c) {
        if (sel.right_masks[i][c]) {
          sum_sq += r[c].squaredNorm();
          ++count;
        }
      }
    }
    result.pairs.push_back(pr);
  }
  result.pairs_used = static_cast<int>(both.size());
  result.rms_px = std::sqrt(sum_sq / std::max(1, count));
  const int n_intr = static_cast<int>(state.left.size());
  int n_params = 2 * n_intr + 6;
  for (char a : sel.active) n_params += 6 * (a != 0);
  const int dof = 2 * count - n_params + (state.prior_weight > 0 ? 6 : 0);
  const double sigma = dof > 0 ? std::sqrt(2.0 * *final_cost / dof) : std::nan("");

  result.left = internal::CameraOf({state.lens, state.left, {}, 0.0}, cv::Size(lc.width, lc.height));
  result.right = internal::CameraOf({state.lens, state.right, {}, 0.0}, cv::Size(rc.width, rc.height));
  result.right_from_left = internal::FromPoseBlock(state.right_from_left.data());

  // Covariance of both cameras and the relative pose.
  Eigen::MatrixXd cov;
  {
    ceres::Problem problem;
    StereoState copy = state;
    BuildStereoProblem(pairs, sel, RobustLoss::kNone, 1.0, &copy, &problem);
    const std::vector<const double*> blocks = {copy.left.data(), copy.right.data(), copy.right_from_left.data()};
    const int size = 2 * n_intr + 6;
    for (ceres::CovarianceAlgorithmType algorithm : {ceres::SPARSE_QR, ceres::DENSE_SVD}) {
      ceres::Covariance::Options co;
      co.algorithm_type = algorithm;
      co.num_threads = options.num_threads;
      co.apply_loss_function = false;
      ceres::Covariance covariance(co);
      std::vector<std::pair<const double*, const double*>> block_pairs;
      for (size_t a = 0; a < blocks.size(); ++a) {
        for (size_t b = a; b < blocks.size(); ++b) block_pairs.emplace_back(blocks[a], blocks[b]);
      }
      if (!covariance.Compute(block_pairs, &problem)) continue;
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(size, size);
      if (!covariance.GetCovarianceMatrix(blocks, m.data()) || !m.allFinite()) continue;
      cov = Eigen::MatrixXd(m) * (sigma * sigma);
      break;
    }
    if (cov.size() == 0) result.covariance_note = "the joint covariance is singular: add pairs with more varied board poses";
  }
  const std::vector<std::string> names = IntrinsicNames(options.lens);
  for (int i = 0; i < n_intr; ++i) {
    result.left_intrinsics.push_back({names[static_cast<size_t>(i)], state.left[static_cast<size_t>(i)],
                                      cov.size() ? std::sqrt(std::max(0.0, cov(i, i))) : std::nan("")});
    result.right_intrinsics.push_back({names[static_cast<size_t>(i)], state.right[static_cast<size_t>(i)],
                                       cov.size() ? std::sqrt(std::max(0.0, cov(n_intr + i, n_intr + i))) : std::nan("")});
  }
  const char* pose_names[] = {"rx_deg", "ry_deg", "rz_deg", "tx", "ty", "tz"};
  for (int j = 0; j < 6; ++j) {
    const double scale = j < 3 ? 180.0 / M_PI : 1.0;
    const int k = 2 * n_intr + j;
    result.pose.push_back({pose_names[j], state.right_from_left[static_cast<size_t>(j)] * scale,
                           cov.size() ? std::sqrt(std::max(0.0, cov(k, k))) * scale : std::nan("")});
  }
  {
    const Eigen::Vector3d t = result.right_from_left.translation;
    double baseline_sd = std::nan("");
    if (cov.size()) {
      const Eigen::Vector3d g = t.normalized();
      const Eigen::Matrix3d ct = cov.block(2 * n_intr + 3, 2 * n_intr + 3, 3, 3);
      baseline_sd = std::sqrt(std::max(0.0, g.dot(ct * g)));
    }
    result.pose.push_back({"baseline", t.norm(), baseline_sd});
  }

  progress.Report(0.95, "rectification");
  auto rect = ComputeRectification(result.left, result.right, result.right_from_left);
  if (!rect.ok()) return rect.error();
  result.rectification = *rect;
  result.epipolar = MeasureEpipolarError(result.left, result.right, result.rectification, pairs);
  std::sort(result.rejected_pairs.begin(), result.rejected_pairs.end(),
            [](const RejectedView& a, const RejectedView& b) { return a.input_index < b.input_index; });
  result.solve_ms = timer.ElapsedMs();
  progress.Report(1.0, "done");
  return result;
}

}  // namespace anthesis::calibration
