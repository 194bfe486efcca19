#include "robot/arm_kinematics.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace anthesis::robot {

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kTwoPi = 2.0 * M_PI;

using Matrix4 = Eigen::Matrix4d;

// Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha).
Matrix4 Dh(double theta, double d, double a, double alpha) {
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(alpha), sa = std::sin(alpha);
  Matrix4 m;
  m << ct, -st * ca, st * sa, a * ct,
       st, ct * ca, -ct * sa, a * st,
       0.0, sa, ca, d,
       0.0, 0.0, 0.0, 1.0;
  return m;
}

// Inverse of a rigid 4x4 transform.
Matrix4 InverseRigid(const Matrix4& m) {
  Matrix4 inv = Matrix4::Identity();
  inv.topLeftCorner<3, 3>() = m.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -inv.topLeftCorner<3, 3>() * m.topRightCorner<3, 1>();
  return inv;
}

Matrix4 ToMatrix(const Rigid3& t) { return t.Matrix(); }

Rigid3 FromMatrix(const Matrix4& m) {
  return Rigid3(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

double WrapPi(double a) {
  a = std::fmod(a + M_PI, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - M_PI;
}

// Orientation error as a rotation vector (base frame): rotate `current` by it to get `target`.
// From the quaternion directly (Eigen's AngleAxis falls back to stableNorm, which g++ 12 warns
// about under -O2 with AVX-512).
Eigen::Vector3d RotationError(const Eigen::Matrix3d& target, const Eigen::Matrix3d& current) {
  Eigen::Quaterniond q(target * current.transpose());
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // the short way round
  const double x = q.x(), y = q.y(), z = q.z();
  const double s = std::sqrt(x * x + y * y + z * z);
  const double scale = s < 1e-12 ? 2.0 : 2.0 * std::atan2(s, q.w()) / s;
  return Eigen::Vector3d(x * scale, y * scale, z * scale);
}

}  // namespace

JointAngles ToDegrees(const JointAngles& q) {
  JointAngles out{};
  for (int i = 0; i < 6; ++i) out[i] = q[i] / kDeg;
  return out;
}

JointAngles FromDegrees(const JointAngles& q) {
  JointAngles out{};
  for (int i = 0; i < 6; ++i) out[i] = q[i] * kDeg;
  return out;
}

Status IkOptions::Validate() const {
  if (!(position_tolerance_mm > 0) || !(orientation_tolerance_rad > 0)) {
    return MakeError(ErrorCode::kInvalidArgument, "IK tolerances must be positive");
  }
  if (max_iterations < 1 || restarts < 0 || !(damping >= 0) || !(orientation_weight_mm > 0)) {
    return MakeError(ErrorCode::kInvalidArgument, "bad IK iteration settings");
  }
  return Status::Ok();
}

double RotationDistance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

Eigen::Quaterniond ApproachOrientation(const Eigen::Vector3d& approach, double spin_rad) {
  const Eigen::Vector3d z = approach.normalized();
  // Any x perpendicular to z, then spun about z.
  Eigen::Vector3d helper = std::fabs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d x = (helper - helper.dot(z) * z).normalized();
  x = Eigen::AngleAxisd(spin_rad, z) * x;
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x, y, z;
  return Eigen::Quaterniond(r).normalized();
}

ArmKinematics::ArmKinematics(ArmProfile profile) : profile_(std::move(profile)) {
  for (int i = 0; i < 6; ++i) {
    const DhJoint& j = profile_.joints[i];
    a_[i] = j.a_mm;
    d_[i] = j.d_mm;
    alpha_[i] = j.alpha_deg * kDeg;
    offset_[i] = j.theta_offset_deg * kDeg;
    min_[i] = j.min_deg * kDeg;
    max_[i] = j.max_deg * kDeg;
  }
  tool_from_flange_ = profile_.flange_from_tool.Inverse();
}

Expected<ArmKinematics> ArmKinematics::Create(const ArmProfile& profile) {
  for (const auto& j : profile.joints) {
    if (!std::isfinite(j.a_mm) || !std::isfinite(j.d_mm) || !std::isfinite(j.alpha_deg) ||
        !(j.max_deg > j.min_deg)) {
      return MakeError(ErrorCode::kInvalidArgument, "arm '" + profile.name + "': bad DH row " + j.name);
    }
  }
  if (profile.ik == IkKind::kUrAnalytic) {
    const double d4 = profile.joints[3].d_mm;
    const double d6 = profile.joints[5].d_mm;
    if (std::fabs(d6) < 1e-9 || std::fabs(profile.joints[1].a_mm) < 1e-9 ||
        std::fabs(profile.joints[2].a_mm) < 1e-9 || !std::isfinite(d4)) {
      return MakeError(ErrorCode::kInvalidArgument, "arm '" + profile.name + "': not a UR-type geometry");
    }
  }
  return ArmKinematics(profile);
}

Rigid3 ArmKinematics::FlangePose(const JointAngles& q) const {
  Matrix4 t = Matrix4::Identity();
  for (int i = 0; i < 6; ++i) t = t * Dh(q[i] + offset_[i], d_[i], a_[i], alpha_[i]);
  return FromMatrix(t);
}

Rigid3 ArmKinematics::Forward(const JointAngles& q) const {
  return FlangePose(q) * profile_.flange_from_tool;
}

std::vector<Eigen::Vector3d> ArmKinematics::JointOrigins(const JointAngles& q) const {
  std::vector<Eigen::Vector3d> origins = {Eigen::Vector3d::Zero()};
  Matrix4 t = Matrix4::Identity();
  for (int i = 0; i < 6; ++i) {
    t = t * Dh(q[i] + offset_[i], d_[i], a_[i], alpha_[i]);
    origins.emplace_back(t.topRightCorner<3, 1>());
  }
  origins.push_back(Forward(q).translation);
  return origins;
}

Eigen::Matrix<double, 6, 6> ArmKinematics::Jacobian(const JointAngles& q) const {
  Eigen::Matrix<double, 6, 6> j;
  Matrix4 frames[7];
  frames[0] = Matrix4::Identity();
  for (int i = 0; i < 6; ++i) frames[i + 1] = frames[i] * Dh(q[i] + offset_[i], d_[i], a_[i], alpha_[i]);
  const Eigen::Vector3d tool = (frames[6] * profile_.flange_from_tool.Matrix()).topRightCorner<3, 1>();
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d z = frames[i].block<3, 1>(0, 2);
    const Eigen::Vector3d o = frames[i].topRightCorner<3, 1>();
    j.block<3, 1>(0, i) = z.cross(tool - o);
    j.block<3, 1>(3, i) = z;
  }
  return j;
}

double ArmKinematics::Manipulability(const JointAngles& q) const {
  Eigen::Matrix<double, 6, 6> j = Jacobian(q);
  j.topRows<3>() *= 1e-3;  // metres, so the measure does not depend on the arm's scale in mm
  return std::fabs(j.determinant());
}

bool ArmKinematics::WithinLimits(const JointAngles& q, double margin) const {
  for (int i = 0; i < 6; ++i) {
    if (!(q[i] >= min_[i] + margin && q[i] <= max_[i] - margin)) return false;
  }
  return true;
}

std::optional<JointAngles> ArmKinematics::WrapIntoLimits(const JointAngles& q, const JointAngles& seed) const {
  JointAngles out{};
  for (int i = 0; i < 6; ++i) {
    // Joint ranges span at most 720 deg, so k in -2..2 covers every equivalent angle.
    double best = 0.0;
    double best_distance = 1e300;
    for (int k = -2; k <= 2; ++k) {
      const double v = q[i] + k * kTwoPi;
      if (v < min_[i] - 1e-12 || v > max_[i] + 1e-12) continue;
      const double distance = std::fabs(v - seed[i]);
      if (distance < best_distance) {
        best_distance = distance;
        best = std::clamp(v, min_[i], max_[i]);
      }
    }
    if (best_distance > 1e299) return std::nullopt;
    out[i] = best;
  }
  return out;
}

IkSolution ArmKinematics::Score(const JointAngles& q, const Rigid3& target, const JointAngles& seed) const {
  IkSolution s;
  s.q = q;
  const Rigid3 pose = Forward(q);
  s.position_error_mm = (pose.translation - target.translation).norm();
  s.orientation_error_rad = RotationDistance(pose.rotation, target.rotation);
  for (int i = 0; i < 6; ++i) s.distance_to_seed = std::max(s.distance_to_seed, std::fabs(q[i] - seed[i]));
  s.manipulability = Manipulability(q);
  return s;
}

std::vector<JointAngles> ArmKinematics::AnalyticCandidates(const Rigid3& base_from_flange, const JointAngles& seed,
                                                           const IkOptions& options) const {
  // UR-type closed form (derived for the standard DH table alpha = 90, 0, 0, 90, -90, 0 and
  // a1 = a4 = a5 = a6 = 0): joint 1 from the wrist point's lateral offset d4, joint 5 from the
  // flange's offset along joint 2's axis, joint 6 from that axis seen in the flange frame, then
  // joints 2-4 as a planar two-link arm.
  std::vector<JointAngles> out;
  const Matrix4 t = ToMatrix(base_from_flange);
  const Eigen::Vector3d p6 = t.topRightCorner<3, 1>();
  const Eigen::Vector3d x6 = t.block<3, 1>(0, 0);
  const Eigen::Vector3d y6 = t.block<3, 1>(0, 1);
  const Eigen::Vector3d z6 = t.block<3, 1>(0, 2);
  const double d1 = d_[0], a2 = a_[1], a3 = a_[2], d4 = d_[3], d5 = d_[4], d6 = d_[5];
  const Eigen::Vector3d p5 = p6 - d6 * z6;
  const double r = std::hypot(p5.x(), p5.y());
  if (r < std::fabs(d4) - 1e-9) return out;  // the wrist point is inside the shoulder's offset
  const double psi = std::atan2(p5.y(), p5.x());
  const double phi = std::asin(std::clamp(d4 / std::max(r, 1e-12), -1.0, 1.0));
  const double theta1_options[2] = {psi + phi, psi + M_PI - phi};
  for (double th1 : theta1_options) {
    const double s1 = std::sin(th1), c1 = std::cos(th1);
    const double c5 = (p6.x() * s1 - p6.y() * c1 - d4) / d6;
    if (std::fabs(c5) > 1.0 + 1e-9) continue;
    const double th5_base = std::acos(std::clamp(c5, -1.0, 1.0));
    for (double th5 : {th5_base, -th5_base}) {
      const double s5 = std::sin(th5);
      double th6 = 0.0;
      if (std::fabs(s5) < options.min_wrist_sine) {
        th6 = seed[5] + offset_[5];  // wrist singular: joints 4 and 6 share one rotation
      } else {
        th6 = std::atan2(-(y6.x() * s1 - y6.y() * c1) / s5, (x6.x() * s1 - x6.y() * c1) / s5);
      }
      // Frame 1 to frame 4, with joints 2-4 in the plane of frame 1's x-y axes.
      const Matrix4 t01 = Dh(th1, d1, 0.0, alpha_[0]);
      const Matrix4 t46 = Dh(th5, d5, 0.0, alpha_[4]) * Dh(th6, d6, 0.0, alpha_[5]);
      const Matrix4 t14 = InverseRigid(t01) * t * InverseRigid(t46);
      const double x = t14(0, 3), y = t14(1, 3);
      const double c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
      if (std::fabs(c3) > 1.0 + 1e-9) continue;
      const double th3_base = std::acos(std::clamp(c3, -1.0, 1.0));
      for (double th3 : {th3_base, -th3_base}) {
        const double th2 = std::atan2(y, x) - std::atan2(a3 * std::sin(th3), a2 + a3 * std::cos(th3));
        const Matrix4 t13 = Dh(th2, d_[1], a2, alpha_[1]) * Dh(th3, d_[2], a3, alpha_[2]);
        const Matrix4 t34 = InverseRigid(t13) * t14;
        const double th4 = std::atan2(t34(1, 0), t34(0, 0));
        JointAngles q = {th1, th2, th3, th4, th5, th6};
        for (int i = 0; i < 6; ++i) q[i] = WrapPi(q[i] - offset_[i]);
        out.push_back(q);
      }
    }
  }
  return out;
}

Expected<IkSolution> ArmKinematics::SolveNumeric(const Rigid3& target, const JointAngles& seed,
                                                 const IkOptions& options) const {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  const Eigen::Matrix3d target_r = target.RotationMatrix();
  // Starts: the seed, the ready pose, then spread-out poses inside the limits.
  std::vector<JointAngles> starts = {seed, FromDegrees(profile_.ready_joints_deg)};
  for (int k = 0; k < options.restarts; ++k) {
    JointAngles s{};
    for (int i = 0; i < 6; ++i) {
      // A low-discrepancy sequence (golden ratio per joint) over each joint's range.
      const double u = std::fmod(0.5 + (k + 1) * 0.6180339887 * (i + 1), 1.0);
      s[i] = min_[i] + u * (max_[i] - min_[i]);
    }
    starts.push_back(s);
  }
  const double w = options.orientation_weight_mm;
  std::optional<IkSolution> best;
  for (const JointAngles& start : starts) {
    JointAngles q = start;
    for (int i = 0; i < 6; ++i) q[i] = std::clamp(q[i], min_[i], max_[i]);
    for (int it = 0; it < options.max_iterations; ++it) {
      const Rigid3 pose = Forward(q);
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = target.translation - pose.translation;
      e.tail<3>() = w * RotationError(target_r, pose.RotationMatrix());
      if (e.head<3>().norm() < options.position_tolerance_mm &&
          e.tail<3>().norm() / w < options.orientation_tolerance_rad) {
        break;
      }
      Eigen::Matrix<double, 6, 6> j = Jacobian(q);
      j.bottomRows<3>() *= w;
      const Eigen::Matrix<double, 6, 6> a =
          j * j.transpose() + options.damping * options.damping * Eigen::Matrix<double, 6, 6>::Identity();
      Eigen::Matrix<double, 6, 1> dq = j.transpose() * a.partialPivLu().solve(e);
      const double step = dq.cwiseAbs().maxCoeff();
      if (step > 0.5) dq *= 0.5 / step;  // keep each step inside the linear region
      for (int i = 0; i < 6; ++i) q[i] = std::clamp(q[i] + dq[i], min_[i], max_[i]);
    }
    IkSolution s = Score(q, target, seed);
    if (s.position_error_mm < options.position_tolerance_mm * 10 &&
        s.orientation_error_rad < options.orientation_tolerance_rad * 10) {
      if (!best || s.distance_to_seed < best->distance_to_seed) best = s;
      if (&start == &starts[0]) break;  // converged from the seed: nearest by construction
    }
  }
  if (!best) return MakeError(ErrorCode::kUnreachable, "no joint solution found for the pose (numeric IK)");
  return *best;
}

std::vector<IkSolution> ArmKinematics::SolveAll(const Rigid3& base_from_tool, const JointAngles& seed,
                                                const IkOptions& options) const {
  std::vector<IkSolution> out;
  if (!analytic()) {
    auto s = SolveNumeric(base_from_tool, seed, options);
    if (s.ok()) out.push_back(*s);
    return out;
  }
  const Rigid3 base_from_flange = base_from_tool * tool_from_flange_;
  for (const JointAngles& raw : AnalyticCandidates(base_from_flange, seed, options)) {
    auto wrapped = WrapIntoLimits(raw, seed);
    if (!wrapped) continue;
    IkSolution s = Score(*wrapped, base_from_tool, seed);
    if (s.position_error_mm > 1e-3 || s.orientation_error_rad > 1e-6) {
      // At the edge of the workspace the closed form loses digits: polish numerically.
      IkOptions polish = options;
      polish.restarts = 0;
      auto refined = SolveNumeric(base_from_tool, *wrapped, polish);
      if (!refined.ok() || refined->distance_to_seed > s.distance_to_seed + 0.2) continue;
      s = Score(refined->q, base_from_tool, seed);
      if (s.position_error_mm > 1e-3 || s.orientation_error_rad > 1e-6) continue;
    }
    out.push_back(s);
  }
  std::sort(out.begin(), out.end(),
            [](const IkSolution& a, const IkSolution& b) { return a.distance_to_seed < b.distance_to_seed; });
  return out;
}

Expected<IkSolution> ArmKinematics::Solve(const Rigid3& base_from_tool, const JointAngles& seed,
                                          const IkOptions& options) const {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (!base_from_tool.translation.allFinite() || !base_from_tool.rotation.coeffs().allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "IK target is not a finite pose");
  }
  if (!analytic()) return SolveNumeric(base_from_tool, seed, options);
  const std::vector<IkSolution> all = SolveAll(base_from_tool, seed, options);
  if (all.empty()) {
    const Rigid3 base_from_flange = base_from_tool * tool_from_flange_;
    const bool geometric = !AnalyticCandidates(base_from_flange, seed, options).empty();
    return MakeError(ErrorCode::kUnreachable, geometric ? "pose reachable only outside the joint limits"
                                                        : "pose out of the arm's reach");
  }
  return all.front();
}

Expected<ReachResult> ReachWithApproach(const ArmKinematics& arm, const Eigen::Vector3d& point,
                                        const Eigen::Vector3d& approach, const JointAngles& seed,
                                        const ReachOptions& options) {
  if (!point.allFinite() || !approach.allFinite() || approach.norm() < 1e-9) {
    return MakeError(ErrorCode::kInvalidArgument, "reach query needs a finite point and a non-zero approach");
  }
  if (options.spin_samples < 1) return MakeError(ErrorCode::kInvalidArgument, "spin samples must be >= 1");
  std::optional<ReachResult> best;
  int geometric = 0;
  int singular = 0;
  for (int k = 0; k < options.spin_samples; ++k) {
    const double spin = kTwoPi * k / options.spin_samples;
    const Rigid3 pose(ApproachOrientation(approach, spin), point);
    for (const IkSolution& s : arm.SolveAll(pose, seed, options.ik)) {
      ++geometric;
      if (s.manipulability < options.min_manipulability) {
        ++singular;
        continue;
      }
      if (!best || s.distance_to_seed < best->solution.distance_to_seed) best = ReachResult{s, spin, pose};
    }
  }
  if (!best) {
    return MakeError(ErrorCode::kUnreachable,
                     geometric == 0 ? "no tool orientation about that approach axis is reachable"
                                    : (singular == geometric ? "only singular arm poses reach it"
                                                             : "reachable only outside the joint limits"));
  }
  return *best;
}

}  // namespace anthesis::robot
