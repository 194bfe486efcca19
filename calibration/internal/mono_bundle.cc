#include "calibration/internal/mono_bundle.h"

#include <mutex>

#include <ceres/covariance.h>
#include <glog/logging.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "calibration/internal/ceres_costs.h"

namespace anthesis::calibration::internal {

CornerSelection CornerSelection::All(const std::vector<BoardObservation>& views) {
  CornerSelection selection;
  selection.active.assign(views.size(), 1);
  for (const BoardObservation& view : views) selection.masks.emplace_back(view.corners_px.size(), 1);
  return selection;
}

int CornerSelection::ActiveViewCount() const {
  int n = 0;
  for (char a : active) n += a != 0;
  return n;
}

int CornerSelection::CornerCount() const {
  int n = 0;
  for (size_t v = 0; v < masks.size(); ++v) {
    if (!active[v]) continue;
    for (char m : masks[v]) n += m != 0;
  }
  return n;
}

namespace {

// Adds every selected corner to the problem. Returns the number of residual blocks.
int BuildProblem(const std::vector<BoardObservation>& views, const CornerSelection& selection,
                 RobustLoss loss, double loss_scale, MonoBundleState* state, ceres::Problem* problem) {
  int blocks = 0;
  DispatchLens(state->lens, [&](auto lens_tag) {
    constexpr LensModel kLens = decltype(lens_tag)::value;
    for (size_t v = 0; v < views.size(); ++v) {
      if (!selection.active[v]) continue;
      const BoardObservation& view = views[v];
      for (size_t c = 0; c < view.corners_px.size(); ++c) {
        if (!selection.masks[v][c]) continue;
        problem->AddResidualBlock(BoardCornerCost<kLens>::Create(view.corners_px[c], view.board_points[c]),
                                  MakeLoss(loss, loss_scale), state->intrinsics.data(), state->poses[v].data());
        ++blocks;
      }
    }
    if constexpr (kLens == LensModel::kPinhole8) {
      if (state->rational_prior_weight > 0) {
        for (int index : {4 + 5, 4 + 6, 4 + 7}) {  // k4 k5 k6
          problem->AddResidualBlock(
              IntrinsicPriorCost<kIntrinsicCount<kLens>>::Create(index, state->rational_prior_weight), nullptr,
              state->intrinsics.data());
        }
      }
    }
  });
  return blocks;
}

}  // namespace

void QuietCeresLogging() {
  static std::once_flag once;
  std::call_once(once, [] { FLAGS_minloglevel = google::GLOG_FATAL; });
}

Expected<BundleOutcome> SolveMonoBundle(const std::vector<BoardObservation>& views,
                                        const CornerSelection& selection,
                                        const BundleSettings& settings, MonoBundleState* state) {
  QuietCeresLogging();
  if (state->poses.size() != views.size() || selection.masks.size() != views.size()) {
    return MakeError(ErrorCode::kInternal, "bundle adjustment state does not match the views");
  }
  ceres::Problem problem;
  const int blocks = BuildProblem(views, selection, settings.loss, settings.loss_scale_px, state, &problem);
  if (blocks == 0) return MakeError(ErrorCode::kInvalidArgument, "bundle adjustment has no corners to fit");
  if (settings.fix_intrinsics) problem.SetParameterBlockConstant(state->intrinsics.data());

  ceres::Solver::Options options = SolverOptions(settings.max_iterations, settings.num_threads);
  ProgressIterationCallback callback(settings.progress, settings.progress_from, settings.progress_to,
                                     settings.stage, settings.max_iterations);
  options.callbacks.push_back(&callback);

  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  BundleOutcome outcome;
  outcome.iterations = static_cast<int>(summary.iterations.size());
  outcome.final_cost = summary.final_cost;
  if (summary.termination_type == ceres::USER_FAILURE) {
    outcome.cancelled = true;
    return outcome;
  }
  if (!summary.IsSolutionUsable()) {
    return MakeError(ErrorCode::kInternal, "bundle adjustment failed: " + summary.message);
  }
  return outcome;
}

Expected<Eigen::MatrixXd> MonoBundleCovariance(const std::vector<BoardObservation>& views,
                                               const CornerSelection& selection,
                                               const MonoBundleState& state, int num_threads) {
  QuietCeresLogging();
  MonoBundleState copy = state;  // the problem needs mutable blocks; values are not changed
  ceres::Problem problem;
  BuildProblem(views, selection, RobustLoss::kNone, 1.0, &copy, &problem);
  std::vector<const double*> blocks = {copy.intrinsics.data()};
  for (size_t v = 0; v < views.size(); ++v) {
    if (selection.active[v]) blocks.push_back(copy.poses[v].data());
  }
  int size = 0;
  for (const double* block : blocks) size += problem.ParameterBlockSize(block);

  // Sparse QR is fast and exact for a full-rank Jacobian; dense SVD copes with a nearly
  // singular one (a rational model on few views) and tells us so.
  for (ceres::CovarianceAlgorithmType algorithm : {ceres::SPARSE_QR, ceres::DENSE_SVD}) {
    ceres::Covariance::Options options;
    options.algorithm_type = algorithm;
    options.num_threads = num_threads;
    options.apply_loss_function = false;
    ceres::Covariance covariance(options);
    if (!covariance.Compute(blocks, &problem)) continue;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> matrix(size, size);
    if (!covariance.GetCovarianceMatrix(blocks, matrix.data())) continue;
    if (!matrix.allFinite()) continue;
    return Eigen::MatrixXd(matrix);
  }
  return MakeError(ErrorCode::kFailedPrecondition,
                   "the parameters are not all determined by these views (singular Jacobian); add views "
                   "with more tilt and coverage or use a simpler lens model");
}

std::vector<Eigen::Vector2d> ViewResiduals(const BoardObservation& view, const MonoBundleState& state,
                                           int view_index) {
  std::vector<Eigen::Vector2d> residuals(view.corners_px.size());
  DispatchLens(state.lens, [&](auto lens_tag) {
    constexpr LensModel kLens = decltype(lens_tag)::value;
    const double* pose = state.poses[static_cast<size_t>(view_index)].data();
    for (size_t c = 0; c < view.corners_px.size(); ++c) {
      const BoardCornerCost<kLens> cost(view.corners_px[c], view.board_points[c]);
      double r[2];
      if (cost(state.intrinsics.data(), pose, r)) {
        residuals[c] = {r[0], r[1]};
      } else {
        residuals[c] = {std::nan(""), std::nan("")};
      }
    }
  });
  return residuals;
}

CameraModel CameraOf(const MonoBundleState& state, cv::Size image_size) {
  CameraModel camera;
  camera.width = image_size.width;
  camera.height = image_size.height;
  camera.lens = state.lens;
  FromIntrinsicsBlock(state.intrinsics.data(), &camera);
  return camera;
}

}  // namespace anthesis::calibration::internal
