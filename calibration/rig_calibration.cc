#include "calibration/internal/eigen_gcc12_workaround.h"  // first: silences GCC 12 false positives
#include "calibration/rig_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>
#include <ceres/covariance.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <opencv2/calib3d.hpp>

#include "calibration/internal/ceres_costs.h"
#include "calibration/internal/mono_bundle.h"
#include "calibration/internal/pose_params.h"

namespace anthesis::calibration {

using internal::PoseBlock;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

Eigen::Quaterniond AverageRotation(const std::vector<Eigen::Quaterniond>& rotations) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const Eigen::Quaterniond& q : rotations) {
    Eigen::Vector4d c = q.coeffs();
    if (c.dot(rotations.front().coeffs()) < 0) c = -c;
    sum += c;
  }
  Eigen::Quaterniond out;
  out.coeffs() = sum.normalized();
  return out;
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Board corner seen from gantry position p: camera_from_board = (R_b, a - R (s * p)).
template <LensModel kLens>
struct GantryCornerCost {
  GantryCornerCost(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point, const Eigen::Vector3d& position,
                   const std::vector<double>& intrinsics)
      : observed_(observed), board_point_(board_point), position_(position), intrinsics_(intrinsics) {}

  // One block per axis scale, so the unmoved ones can be held constant without a manifold.
  template <typename T>
  bool operator()(const T* camera_from_gantry, const T* scale_x, const T* scale_y, const T* scale_z, const T* offset,
                  const T* board_rotation, T* residual) const {
    const T board[3] = {T(board_point_.x()), T(board_point_.y()), T(board_point_.z())};
    T rotated[3];
    ceres::AngleAxisRotatePoint(board_rotation, board, rotated);
    const T travel[3] = {scale_x[0] * position_.x(), scale_y[0] * position_.y(), scale_z[0] * position_.z()};
    T moved[3];
    ceres::AngleAxisRotatePoint(camera_from_gantry, travel, moved);
    const T point[3] = {rotated[0] + offset[0] - moved[0], rotated[1] + offset[1] - moved[1], rotated[2] + offset[2] - moved[2]};
    T k[internal::kIntrinsicCount<kLens>];
    for (int i = 0; i < internal::kIntrinsicCount<kLens>; ++i) k[i] = T(intrinsics_[static_cast<size_t>(i)]);
    T pixel[2];
    if (!internal::ProjectPoint<kLens>(k, point, pixel)) return false;
    residual[0] = T(observed_.x()) - pixel[0];
    residual[1] = T(observed_.y()) - pixel[1];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point,
                                     const Eigen::Vector3d& position, const std::vector<double>& intrinsics) {
    return new ceres::AutoDiffCostFunction<GantryCornerCost, 2, 3, 1, 1, 1, 3, 3>(
        new GantryCornerCost(observed, board_point, position, intrinsics));
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d board_point_;
  Eigen::Vector3d position_;
  std::vector<double> intrinsics_;
};

// Board corner through a known chain: camera_from_board = mount^-1 * A * board_mount.
template <LensModel kLens>
struct ChainCornerCost {
  ChainCornerCost(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point, const Rigid3& a,
                  const std::vector<double>& intrinsics)
      : observed_(observed), board_point_(board_point), a_(a.Matrix()), intrinsics_(intrinsics) {}

  template <typename T>
  bool operator()(const T* mount, const T* board_mount, T* residual) const {
    const T board[3] = {T(board_point_.x()), T(board_point_.y()), T(board_point_.z())};
    T q[3];
    internal::TransformPoint(board_mount, board, q);
    T r[3];
    for (int i = 0; i < 3; ++i) r[i] = T(a_(i, 0)) * q[0] + T(a_(i, 1)) * q[1] + T(a_(i, 2)) * q[2] + T(a_(i, 3));
    // mount^-1 * r = R^T (r - t): rotate by the negated angle-axis.
    const T shifted[3] = {r[0] - mount[3], r[1] - mount[4], r[2] - mount[5]};
    const T inverse[3] = {-mount[0], -mount[1], -mount[2]};
    T point[3];
    ceres::AngleAxisRotatePoint(inverse, shifted, point);
    T k[internal::kIntrinsicCount<kLens>];
    for (int i = 0; i < internal::kIntrinsicCount<kLens>; ++i) k[i] = T(intrinsics_[static_cast<size_t>(i)]);
    T pixel[2];
    if (!internal::ProjectPoint<kLens>(k, point, pixel)) return false;
    residual[0] = T(observed_.x()) - pixel[0];
    residual[1] = T(observed_.y()) - pixel[1];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed, const Eigen::Vector3d& board_point, const Rigid3& a,
                                     const std::vector<double>& intrinsics) {
    return new ceres::AutoDiffCostFunction<ChainCornerCost, 2, 6, 6>(new ChainCornerCost(observed, board_point, a, intrinsics));
  }

  Eigen::Vector2d observed_;
  Eigen::Vector3d board_point_;
  Eigen::Matrix4d a_;
  std::vector<double> intrinsics_;
};

// Covariance of the given blocks, or an empty matrix when it is singular.
Eigen::MatrixXd Covariance(ceres::Problem* problem, const std::vector<const double*>& blocks, int size) {
  for (ceres::CovarianceAlgorithmType algorithm : {ceres::SPARSE_QR, ceres::DENSE_SVD}) {
    ceres::Covariance::Options options;
    options.algorithm_type = algorithm;
    options.apply_loss_function = false;
    ceres::Covariance covariance(options);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (size_t a = 0; a < blocks.size(); ++a) {
      for (size_t b = a; b < blocks.size(); ++b) pairs.emplace_back(blocks[a], blocks[b]);
    }
    if (!covariance.Compute(pairs, problem)) continue;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(size, size);
    if (!covariance.GetCovarianceMatrix(blocks, m.data()) || !m.allFinite()) continue;
    return Eigen::MatrixXd(m);
  }
  return {};
}

std::vector<Eigen::Vector2d> ChainResiduals(const CameraModel& camera, const Rigid3& mount, const Rigid3& a,
                                            const Rigid3& board_mount, const BoardObservation& view) {
  return ReprojectionResiduals(camera, mount.Inverse() * a * board_mount, view);
}

}  // namespace

Status GantryCalibrationOptions::Validate() const {
  if (!(loss_scale_px > 0) || max_iterations < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "gantry calibration needs a positive loss scale and iterations");
  }
  if (board_origin_in_gantry_mm && !board_origin_in_gantry_mm->allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "the board origin must be finite");
  }
  return Status::Ok();
}

Expected<GantryCalibration> CalibrateCameraToGantry(const CameraModel& camera, const std::vector<GantryObservation>& views,
                                                    const GantryCalibrationOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  internal::QuietCeresLogging();
  if (views.size() < 3) return MakeError(ErrorCode::kFailedPrecondition, "camera-to-gantry needs at least 3 views");
  const size_t n = views.size();
  std::vector<Rigid3> poses;
  for (const GantryObservation& v : views) {
    if (!v.gantry_position_mm.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "a gantry position is not finite");
    auto pose = EstimateBoardPose(camera, v.view);
    if (!pose.ok()) return pose.error();
    poses.push_back(*pose);
  }

  // Which axes moved, and independently of each other.
  Eigen::Vector3d mean_p = Eigen::Vector3d::Zero();
  for (const GantryObservation& v : views) mean_p += v.gantry_position_mm;
  mean_p /= static_cast<double>(n);
  GantryCalibration result;
  std::vector<int> moved;
  for (int j = 0; j < 3; ++j) {
    double spread = 0.0;
    for (const GantryObservation& v : views) spread = std::max(spread, std::abs(v.gantry_position_mm(j) - mean_p(j)));
    result.axis_moved[static_cast<size_t>(j)] = spread > 1e-3;
    if (result.axis_moved[static_cast<size_t>(j)]) moved.push_back(j);
  }
  if (moved.size() < 2) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "the gantry positions move fewer than two axes: the camera-from-gantry rotation needs motion along two");
  }
  const int k = static_cast<int>(moved.size());
  Eigen::MatrixXd design(static_cast<int>(n), k + 1);
  Eigen::MatrixXd targets(static_cast<int>(n), 3);
  for (size_t i = 0; i < n; ++i) {
    design(static_cast<int>(i), 0) = 1.0;
    for (int c = 0; c < k; ++c) design(static_cast<int>(i), c + 1) = -(views[i].gantry_position_mm(moved[static_cast<size_t>(c)]));
    targets.row(static_cast<int>(i)) = poses[i].translation.transpose();
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(design);
  if (qr.rank() < k + 1) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "the gantry positions do not move each axis independently (use a grid, not a diagonal line)");
  }
  const Eigen::MatrixXd solution = qr.solve(targets);  // row 0: a; row 1 + c: column m_c of M
  const Eigen::MatrixXd fit_residual = design * solution - targets;
  result.linear_fit_rms_mm = std::sqrt(fit_residual.squaredNorm() / static_cast<double>(n));

  // M = R S: columns give each axis's direction in the camera and its travel scale.
  Eigen::Matrix3d directions = Eigen::Matrix3d::Zero();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  for (int c = 0; c < k; ++c) {
    const Eigen::Vector3d m = solution.row(c + 1).transpose();
    const int j = moved[static_cast<size_t>(c)];
    scale(j) = m.norm();
    directions.col(j) = m / m.norm();
  }
  if (k == 2) {
    const int missing = 3 - moved[0] - moved[1];
    directions.col(missing) = directions.col((missing + 1) % 3).cross(directions.col((missing + 2) % 3)).normalized();
  }
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      if (!result.axis_moved[static_cast<size_t>(a)] || !result.axis_moved[static_cast<size_t>(b)]) continue;
      const int slot = a == 0 ? (b == 1 ? 0 : 1) : 2;  // XY, XZ, YZ
      result.axis_angles_deg(slot) = std::acos(std::clamp(directions.col(a).dot(directions.col(b)), -1.0, 1.0)) * kRadToDeg;
    }
  }
  const Eigen::Matrix3d rotation = NearestRotation(directions);

  // Ceres refinement on the corners.
  std::vector<Eigen::Quaterniond> board_rotations;
  for (const Rigid3& p : poses) board_rotations.push_back(p.rotation);
  double camera_from_gantry[3];
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(rotation.data()), camera_from_gantry);
  double scale_block[3] = {scale.x(), scale.y(), scale.z()};
  double offset[3] = {solution(0, 0), solution(0, 1), solution(0, 2)};
  const Eigen::Matrix3d board_r = AverageRotation(board_rotations).toRotationMatrix();
  double board_rotation[3];
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(board_r.data()), board_rotation);
  const std::vector<double> intrinsics = internal::ToIntrinsicsBlock(camera);
  ceres::Problem problem;
  int corners = 0;
  internal::DispatchLens(camera.lens, [&](auto tag) {
    constexpr LensModel kLens = decltype(tag)::value;
    for (const GantryObservation& v : views) {
      for (size_t c = 0; c < v.view.corners_px.size(); ++c) {
        problem.AddResidualBlock(
            GantryCornerCost<kLens>::Create(v.view.corners_px[c], v.view.board_points[c], v.gantry_position_mm, intrinsics),
            internal::MakeLoss(options.loss, options.loss_scale_px), camera_from_gantry, &scale_block[0], &scale_block[1],
            &scale_block[2], offset, board_rotation);
        ++corners;
      }
    }
  });
  if (!options.estimate_axis_scale) {
    for (int j = 0; j < 3; ++j) scale_block[j] = 1.0;
  }
  std::vector<const double*> covariance_blocks = {camera_from_gantry};
  for (int j = 0; j < 3; ++j) {
    if (!result.axis_moved[static_cast<size_t>(j)] || !options.estimate_axis_scale) {
      problem.SetParameterBlockConstant(&scale_block[j]);
    } else {
      covariance_blocks.push_back(&scale_block[j]);
    }
  }
  const int scale_blocks = static_cast<int>(covariance_blocks.size()) - 1;
  covariance_blocks.push_back(offset);  // last: the camera position needs it with the rotation
  const ceres::Solver::Options solver = internal::SolverOptions(options.max_iterations, 1, ceres::DENSE_QR);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) return MakeError(ErrorCode::kInternal, "camera-to-gantry refinement failed: " + summary.message);
  const double sigma = std::sqrt(2.0 * summary.final_cost / std::max(1, 2 * corners - 12));
  const Eigen::MatrixXd cov = Covariance(&problem, covariance_blocks, 3 + scale_blocks + 3);
  if (cov.size()) {
    const int o = 3 + scale_blocks;
    result.rotation_offset_covariance.topLeftCorner<3, 3>() = cov.topLeftCorner(3, 3) * sigma * sigma;
    result.rotation_offset_covariance.topRightCorner<3, 3>() = cov.block(0, o, 3, 3) * sigma * sigma;
    result.rotation_offset_covariance.bottomLeftCorner<3, 3>() = cov.block(o, 0, 3, 3) * sigma * sigma;
    result.rotation_offset_covariance.bottomRightCorner<3, 3>() = cov.block(o, o, 3, 3) * sigma * sigma;
  }

  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(camera_from_gantry, ceres::ColumnMajorAdapter3x3(r.data()));
  result.camera_from_gantry = Eigen::Quaterniond(r).normalized();
  int slot = 3;  // covariance rows: rotation (3), then the estimated scales in axis order
  for (int j = 0; j < 3; ++j) {
    if (cov.size()) result.rotation_std_deg(j) = std::sqrt(std::max(0.0, cov(j, j))) * sigma * kRadToDeg;
    if (result.axis_moved[static_cast<size_t>(j)] && options.estimate_axis_scale) {
      result.axis_scale(j) = scale_block[j];
      result.steps_per_mm_factor(j) = 1.0 / scale_block[j];
      if (cov.size()) result.axis_scale_std(j) = std::sqrt(std::max(0.0, cov(slot, slot))) * sigma;
      ++slot;
    }
  }
  Eigen::Matrix3d rb;
  ceres::AngleAxisToRotationMatrix(board_rotation, ceres::ColumnMajorAdapter3x3(rb.data()));
  result.camera_from_board_at_zero = Rigid3(rb, Eigen::Vector3d(offset[0], offset[1], offset[2]));

  double sum = 0.0;
  int count = 0;
  for (const GantryObservation& v : views) {
    const Eigen::Vector3d travel(scale_block[0] * v.gantry_position_mm.x(), scale_block[1] * v.gantry_position_mm.y(),
                                 scale_block[2] * v.gantry_position_mm.z());
    const Rigid3 pose(rb, Eigen::Vector3d(offset[0], offset[1], offset[2]) - r * travel);
    const std::vector<Eigen::Vector2d> res = ReprojectionResiduals(camera, pose, v.view);
    result.view_rms_px.push_back(RmsOf(res));
    for (const Eigen::Vector2d& e : res) {
      sum += e.squaredNorm();
      ++count;
    }
  }
  result.rms_px = std::sqrt(sum / std::max(1, count));

  const char* axis_names = "XYZ";
  std::string moved_text;
  for (int j : moved) moved_text += axis_names[j];
  if (options.board_origin_in_gantry_mm) {
    const CameraPlacement placed = PlaceCamera(result, *options.board_origin_in_gantry_mm);
    result.camera_in_gantry_at_zero_mm = placed.camera_in_gantry_at_zero_mm;
    if (placed.std_mm.allFinite()) result.camera_in_gantry_std_mm = placed.std_mm;
    result.translation_observable = true;
    result.observability = "rotation from the " + moved_text + " moves; camera position from the given board origin";
  } else {
    result.observability = "rotation from the " + moved_text +
                           " moves; pure translations cannot show where the camera sits on the carriage: give the board "
                           "origin in gantry coordinates (touch it off) to place it";
  }
  if (k == 2) {
    result.observability += "; the unmoved axis " + std::string(1, axis_names[3 - moved[0] - moved[1]]) +
                            " is taken square to the other two and its scale is unknown";
  }
  return result;
}

CameraPlacement PlaceCamera(const GantryCalibration& solved, const Eigen::Vector3d& board_origin_in_gantry_mm,
                            double board_origin_std_mm) {
  // a = R (b - c)  =>  c = b - R^T a, with R = camera_from_gantry and a the board's origin seen
  // from machine position 0.
  const Eigen::AngleAxisd angle_axis(solved.camera_from_gantry);
  const Eigen::Vector3d w = angle_axis.angle() * angle_axis.axis();
  const Eigen::Vector3d a = solved.camera_from_board_at_zero.translation;
  auto centre = [&](const Eigen::Vector3d& rotation_vector, const Eigen::Vector3d& offset) {
    const double angle = rotation_vector.norm();
    const Eigen::Matrix3d r = angle > 0.0 ? Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix()
                                          : Eigen::Matrix3d::Identity();
    return Eigen::Vector3d(board_origin_in_gantry_mm - r.transpose() * offset);
  };
  CameraPlacement out;
  out.camera_in_gantry_at_zero_mm = centre(w, a);
  if (!solved.rotation_offset_covariance.allFinite()) return out;
  // First-order propagation; the rotation's Jacobian by central differences.
  Eigen::Matrix<double, 3, 6> jacobian;
  constexpr double kStep = 1e-6;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    step(k) = kStep;
    jacobian.col(k) = (centre(w + step, a) - centre(w - step, a)) / (2.0 * kStep);
  }
  jacobian.rightCols<3>() = -Eigen::AngleAxisd(w.norm(), w.norm() > 0 ? Eigen::Vector3d(w.normalized()) : Eigen::Vector3d::UnitX())
                                 .toRotationMatrix()
                                 .transpose();
  const Eigen::Matrix3d covariance = jacobian * solved.rotation_offset_covariance * jacobian.transpose() +
                                     Eigen::Matrix3d::Identity() * board_origin_std_mm * board_origin_std_mm;
  out.std_mm = covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  return out;
}

const char* HandEyeSetupName(HandEyeSetup setup) {
  return setup == HandEyeSetup::kEyeInHand ? "eye_in_hand" : "eye_to_hand";
}

Status HandEyeOptions::Validate() const {
  if (!(loss_scale_px > 0) || max_iterations < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "hand-eye calibration needs a positive loss scale and iterations");
  }
  return Status::Ok();
}

Expected<HandEyeCalibration> CalibrateHandEye(const CameraModel& camera, const std::vector<HandEyeObservation>& views,
                                              const HandEyeOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  internal::QuietCeresLogging();
  if (views.size() < 3) return MakeError(ErrorCode::kFailedPrecondition, "hand-eye calibration needs at least 3 views");
  const bool in_hand = options.setup == HandEyeSetup::kEyeInHand;
  std::vector<Rigid3> camera_from_board;
  std::vector<Rigid3> chain;  // A_i: camera_from_board_i = mount^-1 * A_i * board_mount
  for (const HandEyeObservation& v : views) {
    if (!v.base_from_gripper.translation.allFinite() || !v.base_from_gripper.rotation.coeffs().allFinite()) {
      return MakeError(ErrorCode::kInvalidArgument, "a robot pose is not finite");
    }
    auto pose = EstimateBoardPose(camera, v.view);
    if (!pose.ok()) return pose.error();
    camera_from_board.push_back(*pose);
    chain.push_back(in_hand ? v.base_from_gripper.Inverse() : v.base_from_gripper);
  }
  // Rotations about at least two axes, or the mount's rotation is not determined.
  {
    Eigen::Vector3d first_axis = Eigen::Vector3d::Zero();
    bool two_axes = false;
    for (size_t i = 1; i < views.size() && !two_axes; ++i) {
      const Eigen::AngleAxisd rel(views[0].base_from_gripper.rotation.conjugate() * views[i].base_from_gripper.rotation);
      if (rel.angle() < 2.0 * M_PI / 180.0) continue;
      if (first_axis.isZero()) {
        first_axis = rel.axis();
      } else {
        two_axes = first_axis.cross(rel.axis()).norm() > std::sin(5.0 * M_PI / 180.0);
      }
    }
    if (!two_axes) {
      return MakeError(ErrorCode::kFailedPrecondition,
                       "the robot poses rotate about fewer than two axes: the hand-eye transform is not determined");
    }
  }
  std::vector<cv::Mat> r_gripper, t_gripper, r_target, t_target;
  for (size_t i = 0; i < views.size(); ++i) {
    // OpenCV's "gripper2base" is base_from_gripper for eye-in-hand; for eye-to-hand it wants
    // base2gripper in that slot and returns base_from_camera.
    const Rigid3 g = in_hand ? views[i].base_from_gripper : views[i].base_from_gripper.Inverse();
    cv::Mat rg(3, 3, CV_64F);
    cv::Mat rt(3, 3, CV_64F);
    const Eigen::Matrix3d gr = g.RotationMatrix();
    const Eigen::Matrix3d tr = camera_from_board[i].RotationMatrix();
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        rg.at<double>(a, b) = gr(a, b);
        rt.at<double>(a, b) = tr(a, b);
      }
    }
    r_gripper.push_back(rg);
    t_gripper.push_back((cv::Mat_<double>(3, 1) << g.translation.x(), g.translation.y(), g.translation.z()));
    r_target.push_back(rt);
    t_target.push_back((cv::Mat_<double>(3, 1) << camera_from_board[i].translation.x(), camera_from_board[i].translation.y(),
                        camera_from_board[i].translation.z()));
  }
  // Board mount as the average over views of what each view says it is.
  const auto board_mount_for = [&](const Rigid3& mount) {
    std::vector<Eigen::Quaterniond> rotations;
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < views.size(); ++i) {
      const Rigid3 y = chain[i].Inverse() * mount * camera_from_board[i];
      rotations.push_back(y.rotation);
      t += y.translation;
    }
    return Rigid3(AverageRotation(rotations), t / static_cast<double>(views.size()));
  };
  const auto chain_rms = [&](const Rigid3& mount, const Rigid3& board_mount) {
    double sum = 0.0;
    int count = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      for (const Eigen::Vector2d& e : ChainResiduals(camera, mount, chain[i], board_mount, views[i].view)) {
        sum += e.allFinite() ? e.squaredNorm() : 1e12;
        ++count;
      }
    }
    return std::sqrt(sum / std::max(1, count));
  };
  HandEyeCalibration result;
  result.setup = options.setup;
  Rigid3 mount;
  Rigid3 board_mount;
  double best = std::numeric_limits<double>::infinity();
  const std::pair<cv::HandEyeCalibrationMethod, const char*> methods[] = {
      {cv::CALIB_HAND_EYE_PARK, "cv::calibrateHandEye (Park)"},
      {cv::CALIB_HAND_EYE_TSAI, "cv::calibrateHandEye (Tsai)"},
      {cv::CALIB_HAND_EYE_DANIILIDIS, "cv::calibrateHandEye (Daniilidis)"}};
  for (const auto& [method, name] : methods) {
    cv::Mat r;
    cv::Mat t;
    try {
      cv::calibrateHandEye(r_gripper, t_gripper, r_target, t_target, r, t, method);
    } catch (const cv::Exception&) {
      continue;
    }
    if (r.empty() || !cv::checkRange(r) || !cv::checkRange(t)) continue;
    Eigen::Matrix3d re;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) re(a, b) = r.at<double>(a, b);
    }
    const Rigid3 m(NearestRotation(re), Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
    const Rigid3 y = board_mount_for(m);
    const double rms = chain_rms(m, y);
    if (rms < best) {
      best = rms;
      mount = m;
      board_mount = y;
      result.opencv_method = name;
    }
  }
  if (!std::isfinite(best)) return MakeError(ErrorCode::kFailedPrecondition, "cv::calibrateHandEye found no solution for these poses");
  result.opencv_rms_px = best;

  PoseBlock mount_block = internal::ToPoseBlock(mount);
  PoseBlock board_block = internal::ToPoseBlock(board_mount);
  const std::vector<double> intrinsics = internal::ToIntrinsicsBlock(camera);
  ceres::Problem problem;
  int corners = 0;
  internal::DispatchLens(camera.lens, [&](auto tag) {
    constexpr LensModel kLens = decltype(tag)::value;
    for (size_t i = 0; i < views.size(); ++i) {
      const BoardObservation& v = views[i].view;
      for (size_t c = 0; c < v.corners_px.size(); ++c) {
        problem.AddResidualBlock(ChainCornerCost<kLens>::Create(v.corners_px[c], v.board_points[c], chain[i], intrinsics),
                                 internal::MakeLoss(options.loss, options.loss_scale_px), mount_block.data(), board_block.data());
        ++corners;
      }
    }
  });
  const ceres::Solver::Options solver = internal::SolverOptions(options.max_iterations, 1, ceres::DENSE_QR);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) return MakeError(ErrorCode::kInternal, "hand-eye refinement failed: " + summary.message);
  result.camera_mount = internal::FromPoseBlock(mount_block.data());
  result.board_mount = internal::FromPoseBlock(board_block.data());
  result.rms_px = chain_rms(result.camera_mount, result.board_mount);
  for (size_t i = 0; i < views.size(); ++i) {
    result.view_rms_px.push_back(RmsOf(ChainResiduals(camera, result.camera_mount, chain[i], result.board_mount, views[i].view)));
  }
  const double sigma = std::sqrt(2.0 * summary.final_cost / std::max(1, 2 * corners - 12));
  const Eigen::MatrixXd cov = Covariance(&problem, {mount_block.data()}, 6);
  const char* names[] = {"rx_deg", "ry_deg", "rz_deg", "tx_mm", "ty_mm", "tz_mm"};
  for (int j = 0; j < 6; ++j) {
    const double unit = j < 3 ? kRadToDeg : 1.0;
    result.camera_mount_parameters.push_back(
        {names[j], mount_block[static_cast<size_t>(j)] * unit,
         cov.size() ? std::sqrt(std::max(0.0, cov(j, j))) * sigma * unit : std::nan("")});
  }
  return result;
}

}  // namespace anthesis::calibration
