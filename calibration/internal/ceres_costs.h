// Ceres cost functions of the calibration solvers: reprojection of a board corner through a
// chain of pose blocks into a camera of a given lens model. Private to calibration/.
#pragma once

#include <array>
#include <memory>

#include <Eigen/Core>
#include <ceres/autodiff_cost_function.h>
#include <ceres/iteration_callback.h>
#include <ceres/loss_function.h>
#include <ceres/solver.h>

#include "calibration/base/progress.h"
#include "calibration/internal/lens_projection.h"
#include "calibration/mono_calibration.h"

namespace anthesis::calibration::internal {

// Residual = observed - projected; blocks: intrinsics, camera_from_board.
template <LensModel kLens>
struct BoardCornerCost {
  BoardCornerCost(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point)
      : observed_(observed), board_point_(board_point) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* camera_from_board, T* residual) const {
    const T board[3] = {T(board_point_.x()), T(board_point_.y()), T(board_point_.z())};
    T camera[3];
    TransformPoint(camera_from_board, board, camera);
    T pixel[2];
    if (!ProjectPoint<kLens>(intrinsics, camera, pixel)) return false;
    residual[0] = T(observed_.x()) - pixel[0];
    residual[1] = T(observed_.y()) - pixel[1];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point) {
    return new ceres::AutoDiffCostFunction<BoardCornerCost, 2, kIntrinsicCount<kLens>, 6>(
        new BoardCornerCost(observed, board_point));
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d board_point_;
};

// Corner seen by a second camera: camera2_from_board = camera2_from_camera1 * camera1_from_board.
// Blocks: intrinsics of camera 2, camera1_from_board, camera2_from_camera1.
template <LensModel kLens>
struct ChainedCornerCost {
  ChainedCornerCost(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point)
      : observed_(observed), board_point_(board_point) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* first_from_board, const T* second_from_first,
                  T* residual) const {
    const T board[3] = {T(board_point_.x()), T(board_point_.y()), T(board_point_.z())};
    T first[3];
    TransformPoint(first_from_board, board, first);
    T second[3];
    TransformPoint(second_from_first, first, second);
    T pixel[2];
    if (!ProjectPoint<kLens>(intrinsics, second, pixel)) return false;
    residual[0] = T(observed_.x()) - pixel[0];
    residual[1] = T(observed_.y()) - pixel[1];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point) {
    return new ceres::AutoDiffCostFunction<ChainedCornerCost, 2, kIntrinsicCount<kLens>, 6, 6>(
        new ChainedCornerCost(observed, board_point));
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d board_point_;
};

// Zero-mean prior on one entry of the intrinsics block: residual = weight * value.
template <int kSize>
struct IntrinsicPriorCost {
  IntrinsicPriorCost(int index, double weight) : index_(index), weight_(weight) {}
  template <typename T>
  bool operator()(const T* intrinsics, T* residual) const {
    residual[0] = T(weight_) * intrinsics[index_];
    return true;
  }
  static ceres::CostFunction* Create(int index, double weight) {
    return new ceres::AutoDiffCostFunction<IntrinsicPriorCost, 1, kSize>(new IntrinsicPriorCost(index, weight));
  }
  int index_;
  double weight_;
};

// The solver settings every calibration solve shares: tight tolerances (calibration problems
// are small) and no logging (results come back as values).
inline ceres::Solver::Options SolverOptions(int max_iterations, int num_threads,
                                            ceres::LinearSolverType linear_solver = ceres::DENSE_SCHUR) {
  ceres::Solver::Options options;
  options.linear_solver_type = linear_solver;
  options.max_num_iterations = max_iterations;
  options.num_threads = num_threads;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  return options;
}

// Loss for a residual block (nullptr = squared loss); Ceres takes ownership.
inline ceres::LossFunction* MakeLoss(RobustLoss loss, double scale_px) {
  switch (loss) {
    case RobustLoss::kHuber: return new ceres::HuberLoss(scale_px);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(scale_px);
    case RobustLoss::kNone: return nullptr;
  }
  return nullptr;
}

// Forwards Ceres iterations to a Progress (fraction grows towards `to` as iterations pass)
// and aborts the solve when the caller cancels.
class ProgressIterationCallback : public ceres::IterationCallback {
 public:
  ProgressIterationCallback(const Progress* progress, double from, double to, std::string stage,
                            int max_iterations)
      : progress_(progress), from_(from), to_(to), stage_(std::move(stage)), max_iterations_(max_iterations) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (progress_ == nullptr) return ceres::SOLVER_CONTINUE;
    if (progress_->Cancelled()) return ceres::SOLVER_ABORT;
    const double f = std::min(1.0, static_cast<double>(summary.iteration + 1) / std::max(1, max_iterations_ / 4));
    progress_->Report(from_ + (to_ - from_) * f, stage_);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const Progress* progress_;
  double from_;
  double to_;
  std::string stage_;
  int max_iterations_;
};

}  // namespace anthesis::calibration::internal
