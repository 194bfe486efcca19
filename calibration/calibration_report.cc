#include "calibration/internal/eigen_gcc12_workaround.h"  // first: silences GCC 12 false positives
#include "calibration/calibration_report.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "calibration/internal/mono_bundle.h"
#include "calibration/internal/pose_params.h"

namespace anthesis::calibration {

using internal::CornerSelection;
using internal::MonoBundleState;

Expected<CrossValidation> CrossValidate(const std::vector<BoardObservation>& views, const SolveOptions& options,
                                        int folds, const Progress& progress) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (views.size() < 4) {
    return MakeError(ErrorCode::kFailedPrecondition, "cross-validation needs at least 4 views");
  }
  if (folds < 2) return MakeError(ErrorCode::kInvalidArgument, "cross-validation needs at least 2 folds");
  folds = std::min<int>(folds, static_cast<int>(views.size()));
  SolveOptions fold_options = options;
  fold_options.compute_covariance = false;

  CrossValidation result;
  result.folds = folds;
  double sum_sq = 0.0;
  int count = 0;
  double train_sum = 0.0;
  int train_count = 0;
  for (int fold = 0; fold < folds; ++fold) {
    if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "cross-validation cancelled");
    std::vector<BoardObservation> train;
    std::vector<int> held_out;
    for (size_t i = 0; i < views.size(); ++i) {
      if (static_cast<int>(i) % folds == fold) {
        held_out.push_back(static_cast<int>(i));
      } else {
        train.push_back(views[i]);
      }
    }
    auto calibration = CalibrateMono(
        train, fold_options, progress.Sub(static_cast<double>(fold) / folds, static_cast<double>(fold + 1) / folds));
    if (!calibration.ok()) {
      if (calibration.error().code == ErrorCode::kCancelled) return calibration.error();
      continue;  // too few usable views in this fold's training set: it tells us nothing
    }
    train_sum += calibration->rms_px;
    ++train_count;
    for (int index : held_out) {
      const BoardObservation& view = views[static_cast<size_t>(index)];
      auto pose = EstimateBoardPose(calibration->camera, view);
      if (!pose.ok()) continue;
      const std::vector<Eigen::Vector2d> residuals = ReprojectionResiduals(calibration->camera, *pose, view);
      HeldOutView held;
      held.input_index = index;
      held.name = view.name;
      held.fold = fold;
      held.rms_px = RmsOf(residuals);
      for (const Eigen::Vector2d& r : residuals) {
        if (!r.allFinite()) continue;
        sum_sq += r.squaredNorm();
        ++count;
      }
      result.views.push_back(held);
    }
  }
  if (count == 0) {
    return MakeError(ErrorCode::kFailedPrecondition, "no fold of the cross-validation could be solved");
  }
  std::sort(result.views.begin(), result.views.end(),
            [](const HeldOutView& a, const HeldOutView& b) { return a.input_index < b.input_index; });
  result.heldout_rms_px = std::sqrt(sum_sq / count);
  result.train_rms_px = train_sum / std::max(1, train_count);
  progress.Report(1.0, "cross-validation done");
  return result;
}

namespace {

// The bundle state of a finished calibration, indexed like the input views.
void StateOf(const std::vector<BoardObservation>& views, const MonoCalibration& calibration, const SolveOptions& options,
             MonoBundleState* state, CornerSelection* selection) {
  state->lens = calibration.camera.lens;
  state->intrinsics = internal::ToIntrinsicsBlock(calibration.camera);
  state->poses.assign(views.size(), internal::PoseBlock{});
  if (calibration.camera.lens == LensModel::kPinhole8 && options.rational_prior_sigma > 0) {
    state->rational_prior_weight = std::max(0.05, calibration.residual_sigma_px) / options.rational_prior_sigma;
  }
  selection->active.assign(views.size(), 0);
  selection->masks.clear();
  for (const BoardObservation& view : views) selection->masks.emplace_back(view.corners_px.size(), 0);
  for (const ViewResidual& v : calibration.views) {
    const auto i = static_cast<size_t>(v.input_index);
    state->poses[i] = internal::ToPoseBlock(v.camera_from_board);
    selection->active[i] = 1;
    selection->masks[i] = v.inlier;
  }
}

double SelectionRms(const std::vector<BoardObservation>& views, const CornerSelection& selection,
                    const MonoBundleState& state) {
  double sum = 0.0;
  int n = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!selection.active[v]) continue;
    const std::vector<Eigen::Vector2d> r = internal::ViewResiduals(views[v], state, static_cast<int>(v));
    for (size_t c = 0; c < r.size(); ++c) {
      if (!selection.masks[v][c] || !r[c].allFinite()) continue;
      sum += r[c].squaredNorm();
      ++n;
    }
  }
  return n == 0 ? std::nan("") : std::sqrt(sum / n);
}

}  // namespace

Expected<std::vector<ViewRemovalEffect>> ViewRemovalEffects(const std::vector<BoardObservation>& views,
                                                            const MonoCalibration& calibration,
                                                            const SolveOptions& options, const Progress& progress) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  for (const ViewResidual& v : calibration.views) {
    if (v.input_index < 0 || v.input_index >= static_cast<int>(views.size()) ||
        views[static_cast<size_t>(v.input_index)].corners_px.size() != v.inlier.size()) {
      return MakeError(ErrorCode::kInvalidArgument, "the calibration was not solved from these views");
    }
  }
  MonoBundleState full;
  CornerSelection selection;
  StateOf(views, calibration, options, &full, &selection);
  const int n_intrinsics = static_cast<int>(full.intrinsics.size());
  Eigen::MatrixXd information;  // inverse of the intrinsics' covariance block
  if (calibration.covariance.rows() >= n_intrinsics) {
    const Eigen::MatrixXd block = calibration.covariance.topLeftCorner(n_intrinsics, n_intrinsics);
    information = block.completeOrthogonalDecomposition().pseudoInverse();
  }

  std::vector<ViewRemovalEffect> effects;
  const size_t total = calibration.views.size();
  for (size_t k = 0; k < total; ++k) {
    if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "view removal effects cancelled");
    progress.Report(static_cast<double>(k) / total, "effect of removing view " + std::to_string(k + 1));
    const ViewResidual& removed = calibration.views[k];
    CornerSelection without = selection;
    without.active[static_cast<size_t>(removed.input_index)] = 0;
    if (without.ActiveViewCount() < 3) break;
    MonoBundleState state = full;
    internal::BundleSettings settings;
    settings.loss = RobustLoss::kNone;
    settings.max_iterations = options.max_iterations;
    settings.num_threads = options.num_threads;
    auto outcome = internal::SolveMonoBundle(views, without, settings, &state);
    if (!outcome.ok()) continue;
    ViewRemovalEffect effect;
    effect.input_index = removed.input_index;
    effect.name = removed.name;
    Eigen::VectorXd delta(n_intrinsics);
    for (int i = 0; i < n_intrinsics; ++i) {
      delta(i) = state.intrinsics[static_cast<size_t>(i)] - full.intrinsics[static_cast<size_t>(i)];
      effect.intrinsics_change.push_back(delta(i));
    }
    effect.shift_sigmas = information.size() > 0 ? std::sqrt(std::max(0.0, delta.dot(information * delta))) : std::nan("");
    effect.rms_change_px = SelectionRms(views, without, state) - SelectionRms(views, without, full);
    effects.push_back(std::move(effect));
  }
  std::sort(effects.begin(), effects.end(), [](const ViewRemovalEffect& a, const ViewRemovalEffect& b) {
    return a.shift_sigmas > b.shift_sigmas;
  });
  progress.Report(1.0, "view removal effects done");
  return effects;
}

Expected<UncertaintyMap> ComputeUncertaintyMap(const MonoCalibration& calibration, double working_distance,
                                               int cell_px) {
  if (!(working_distance > 0) || !std::isfinite(working_distance)) {
    return MakeError(ErrorCode::kInvalidArgument, "working distance must be a positive number");
  }
  if (cell_px < 2 || cell_px > 1000) return MakeError(ErrorCode::kInvalidArgument, "grid cell must be 2..1000 px");
  const CameraModel& camera = calibration.camera;
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  const int n_intrinsics = 4 + DistortionCount(camera.lens);
  const int n_views = static_cast<int>(calibration.views.size());
  const int n = n_intrinsics + 6 * n_views;
  if (calibration.covariance.rows() != n || calibration.covariance.cols() != n) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "no covariance for this calibration" +
                         (calibration.covariance_note.empty() ? std::string() : ": " + calibration.covariance_note));
  }
  std::vector<internal::PoseBlock> poses;
  std::vector<Rigid3> camera_from_board;
  for (const ViewResidual& v : calibration.views) {
    poses.push_back(internal::ToPoseBlock(v.camera_from_board));
    camera_from_board.push_back(v.camera_from_board);
  }
  const std::vector<double> intrinsics = internal::ToIntrinsicsBlock(camera);
  auto project = [&](const std::vector<double>& block, const Eigen::Vector3d& p) {
    CameraModel c = camera;
    internal::FromIntrinsicsBlock(block.data(), &c);
    return c.Project(p);
  };

  UncertaintyMap map;
  map.working_distance = working_distance;
  map.cell_px = cell_px;
  const int cols = (camera.width - 1) / cell_px + 1;
  const int rows = (camera.height - 1) / cell_px + 1;
  map.std_px = cv::Mat(rows, cols, CV_64F);
  double sum = 0.0;
  Eigen::MatrixXd jacobian(2, n);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector2d pixel(std::min(c * cell_px, camera.width - 1), std::min(r * cell_px, camera.height - 1));
      const Eigen::Vector3d point = camera.BackProject(pixel, working_distance);
      // d(pixel)/d(intrinsics) at the fixed point.
      for (int i = 0; i < n_intrinsics; ++i) {
        const double h = 1e-6 * std::max(1.0, std::abs(intrinsics[static_cast<size_t>(i)]));
        std::vector<double> plus = intrinsics;
        std::vector<double> minus = intrinsics;
        plus[static_cast<size_t>(i)] += h;
        minus[static_cast<size_t>(i)] -= h;
        jacobian.col(i) = (project(plus, point) - project(minus, point)) / (2 * h);
      }
      // d(pixel)/d(point), then the point re-anchored as the mean over boards of
      // camera_from_board_k(perturbed) * board_from_camera_k(nominal) * point.
      Eigen::Matrix<double, 2, 3> d_point;
      for (int a = 0; a < 3; ++a) {
        const double h = 1e-6 * working_distance;
        Eigen::Vector3d plus = point;
        Eigen::Vector3d minus = point;
        plus(a) += h;
        minus(a) -= h;
        d_point.col(a) = (project(intrinsics, plus) - project(intrinsics, minus)) / (2 * h);
      }
      for (int k = 0; k < n_views; ++k) {
        const Eigen::Vector3d in_board = camera_from_board[static_cast<size_t>(k)].Inverse() * point;
        for (int j = 0; j < 6; ++j) {
          const double h = j < 3 ? 1e-7 : 1e-6 * working_distance;
          internal::PoseBlock plus = poses[static_cast<size_t>(k)];
          internal::PoseBlock minus = plus;
          plus[static_cast<size_t>(j)] += h;
          minus[static_cast<size_t>(j)] -= h;
          const Eigen::Vector3d d = (internal::FromPoseBlock(plus.data()) * in_board -
                                     internal::FromPoseBlock(minus.data()) * in_board) / (2 * h);
          jacobian.col(n_intrinsics + 6 * k + j) = d_point * d / n_views;
        }
      }
      const Eigen::Matrix2d cov = jacobian * calibration.covariance * jacobian.transpose();
      const double half_trace = 0.5 * (cov(0, 0) + cov(1, 1));
      const double spread = std::hypot(0.5 * (cov(0, 0) - cov(1, 1)), cov(0, 1));
      const double worst = std::sqrt(std::max(0.0, half_trace + spread));
      map.std_px.at<double>(r, c) = worst;
      sum += worst;
      map.max_px = std::max(map.max_px, worst);
    }
  }
  map.mean_px = sum / (rows * cols);
  // The centre value, computed the same way through the grid's nearest point.
  const int rc = std::clamp(static_cast<int>(std::lround(camera.cy / cell_px)), 0, rows - 1);
  const int cc = std::clamp(static_cast<int>(std::lround(camera.cx / cell_px)), 0, cols - 1);
  map.centre_px = map.std_px.at<double>(rc, cc);
  return map;
}

}  // namespace anthesis::calibration
