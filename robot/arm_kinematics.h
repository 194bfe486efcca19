// Kinematics of a 6R arm from its standard DH table (robot/rig_profile.h ArmProfile): forward
// kinematics of the tool, the geometric Jacobian, inverse kinematics — closed form for UR-type
// wrists (all up to 8 solutions, each wrapped into the joint limits, the one nearest the current
// joints chosen) and damped least squares for any other DH table — and reachability queries
// ("can the nozzle reach this point with this approach direction?").
//
// Units: joint angles in radians inside this API (JointAngles), degrees in profiles and on the
// wire (ToDegrees/FromDegrees). Lengths in mm. Poses are base_from_tool (the tool frame
// expressed in the arm's DH base frame), the tool's +z being the nozzle's spray direction.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"
#include "robot/rig_profile.h"

namespace anthesis::robot {

using JointAngles = std::array<double, 6>;  // radians, DH angles theta_i (offsets excluded)
JointAngles ToDegrees(const JointAngles& q_rad);
JointAngles FromDegrees(const JointAngles& q_deg);

struct IkOptions {
  double position_tolerance_mm = 1e-4;       // numeric solver stop (and success) thresholds
  double orientation_tolerance_rad = 1e-6;
  int max_iterations = 100;                  // per numeric start
  int restarts = 8;                          // extra numeric starts from spread-out seeds
  double damping = 0.05;                     // DLS damping near singularities (mm-equivalent)
  double orientation_weight_mm = 100.0;      // mm per radian when mixing position and angle errors
  double min_wrist_sine = 1e-6;              // below: a wrist singularity, joint 6 keeps the seed
  Status Validate() const;
};

struct IkSolution {
  JointAngles q{};                  // radians, inside the joint limits
  double position_error_mm = 0.0;   // |FK(q) - target|
  double orientation_error_rad = 0.0;
  double distance_to_seed = 0.0;    // max |q_i - seed_i| (radians)
  double manipulability = 0.0;      // sqrt(det(J J^T)) with the position rows in metres
};

class ArmKinematics {
 public:
  static Expected<ArmKinematics> Create(const ArmProfile& profile);

  const ArmProfile& profile() const { return profile_; }
  bool analytic() const { return profile_.ik == IkKind::kUrAnalytic; }

  // Tool pose for joint angles; FlangePose without the tool offset.
  Rigid3 Forward(const JointAngles& q) const;
  Rigid3 FlangePose(const JointAngles& q) const;
  // The six joint frames' origins (base, 1..6) for drawing the arm.
  std::vector<Eigen::Vector3d> JointOrigins(const JointAngles& q) const;
  // Geometric Jacobian of the tool point (rows: linear mm/rad, angular rad/rad), base frame.
  Eigen::Matrix<double, 6, 6> Jacobian(const JointAngles& q) const;
  double Manipulability(const JointAngles& q) const;

  bool WithinLimits(const JointAngles& q, double margin_rad = 0.0) const;

  // Every solution inside the joint limits (analytic solver; for a numeric table, the solutions
  // found from several seeds). Each joint is wrapped (+-2 pi) to the value nearest `seed`.
  std::vector<IkSolution> SolveAll(const Rigid3& base_from_tool, const JointAngles& seed,
                                   const IkOptions& options = {}) const;
  // The solution nearest `seed` (max joint change); kUnreachable when none.
  Expected<IkSolution> Solve(const Rigid3& base_from_tool, const JointAngles& seed,
                             const IkOptions& options = {}) const;
  // Damped least squares from `seed` (used for non-UR tables; exposed for tests and benchmarks).
  Expected<IkSolution> SolveNumeric(const Rigid3& base_from_tool, const JointAngles& seed,
                                    const IkOptions& options = {}) const;

 private:
  explicit ArmKinematics(ArmProfile profile);
  std::vector<JointAngles> AnalyticCandidates(const Rigid3& base_from_flange, const JointAngles& seed,
                                              const IkOptions& options) const;
  std::optional<JointAngles> WrapIntoLimits(const JointAngles& q, const JointAngles& seed) const;
  IkSolution Score(const JointAngles& q, const Rigid3& target, const JointAngles& seed) const;

  ArmProfile profile_;
  Rigid3 tool_from_flange_;
  std::array<double, 6> a_{}, d_{}, alpha_{}, offset_{}, min_{}, max_{};
};

// Orientation error between two rotations (radians).
double RotationDistance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// A tool orientation whose +z is `approach` (unit, base frame), turned by `spin_rad` about it.
Eigen::Quaterniond ApproachOrientation(const Eigen::Vector3d& approach, double spin_rad);

struct ReachOptions {
  int spin_samples = 36;            // rotations about the approach axis tried (the free DOF)
  double min_manipulability = 1e-4; // refuse poses this close to a singularity
  IkOptions ik;
};

struct ReachResult {
  IkSolution solution;
  double spin_rad = 0.0;
  Rigid3 base_from_tool;
};

// Can the tool put its origin at `point_in_base` with its +z along `approach_in_base`? Searches
// the spin about the approach axis and returns the reachable pose nearest `seed`, or
// kUnreachable saying why (out of reach, joint limits, singular).
Expected<ReachResult> ReachWithApproach(const ArmKinematics& arm, const Eigen::Vector3d& point_in_base,
                                        const Eigen::Vector3d& approach_in_base, const JointAngles& seed,
                                        const ReachOptions& options = {});

}  // namespace anthesis::robot
