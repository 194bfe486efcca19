#include "robot/approach_planner.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "robot/grbl_protocol.h"

namespace anthesis::robot {

namespace {

constexpr double kDeg = M_PI / 180.0;

// Distance from point p to the segment [a, b].
double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

double MaxStep(const JointAngles& a, const JointAngles& b) {
  double m = 0.0;
  for (int i = 0; i < 6; ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

std::string Mm(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.1f", v);
  return buffer;
}

}  // namespace

FlowerTarget FlowerInBase(const FlowerTarget& in_carriage, const Rigid3& carriage_from_base) {
  const Rigid3 base_from_carriage = carriage_from_base.Inverse();
  FlowerTarget out = in_carriage;
  out.pistil_mm = base_from_carriage * in_carriage.pistil_mm;
  out.growth_axis = (base_from_carriage.rotation * in_carriage.growth_axis).normalized();
  return out;
}

ApproachOptions ApproachOptions::FromProfile(const PollinationProfile& profile) {
  ApproachOptions o;
  o.standoff_mm = profile.standoff_mm;
  o.approach_distance_mm = profile.approach_distance_mm;
  o.approach_steps = profile.approach_steps;
  o.clearance_mm = profile.clearance_mm;
  return o;
}

Status ApproachOptions::Validate() const {
  if (!(standoff_mm > 0) || !(approach_distance_mm >= 0) || approach_steps < 1 || !(clearance_mm >= 0) ||
      !(max_joint_step_deg > 0) || spin_samples < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "bad approach options");
  }
  return ik.Validate();
}

Expected<ApproachPlan> PlanApproach(const ArmKinematics& arm, const FlowerTarget& target,
                                    const std::vector<FlowerTarget>& others, const JointAngles& current,
                                    const ApproachOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (!target.pistil_mm.allFinite() || !target.growth_axis.allFinite() || target.growth_axis.norm() < 1e-9) {
    return MakeError(ErrorCode::kInvalidArgument, "flower target needs a finite pistil and growth axis");
  }
  const Eigen::Vector3d g = target.growth_axis.normalized();
  const Eigen::Vector3d nozzle_axis = -g;  // the spray goes into the flower
  const Eigen::Vector3d spray_point = target.pistil_mm + options.standoff_mm * g;
  const Eigen::Vector3d start_point = spray_point + options.approach_distance_mm * g;

  // Clearance of the nozzle's path (approach start to spray tip, and on to the pistil where the
  // spray goes) from every other flower's corolla. Independent of the arm's joints.
  ApproachPlan plan;
  for (size_t k = 0; k < others.size(); ++k) {
    const FlowerTarget& other = others[k];
    if (!other.pistil_mm.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "a neighbouring flower is not finite");
    const double gap = SegmentDistance(other.pistil_mm, start_point, target.pistil_mm) - other.radius_mm;
    if (gap < plan.min_clearance_mm) {
      plan.min_clearance_mm = gap;
      plan.closest_flower = static_cast<int>(k);
    }
  }
  if (plan.closest_flower >= 0 && plan.min_clearance_mm < options.clearance_mm) {
    return MakeError(ErrorCode::kUnreachable,
                     "flower " + std::to_string(plan.closest_flower) + " is " + Mm(plan.min_clearance_mm) +
                         " mm from the nozzle path (needs " + Mm(options.clearance_mm) + ")");
  }

  // Each spin about the nozzle axis gives one candidate path; keep the best continuous one.
  std::optional<ApproachPlan> best;
  double best_cost = 1e300;
  std::string last_failure = "no spin about the nozzle axis reaches the spray pose";
  const int n = options.approach_steps;
  const double max_step = options.max_joint_step_deg * kDeg;
  for (int s = 0; s < options.spin_samples; ++s) {
    const double spin = 2.0 * M_PI * s / options.spin_samples;
    const Eigen::Quaterniond orientation = ApproachOrientation(nozzle_axis, spin);
    // Walk from the approach start (seeded by the current joints) to the spray pose.
    std::vector<JointAngles> path;
    JointAngles seed = current;
    double min_manip = 1e300;
    bool ok = true;
    for (int i = 0; i <= n && ok; ++i) {
      const double t = static_cast<double>(i) / n;
      const Rigid3 pose(orientation, start_point + t * (spray_point - start_point));
      auto q = arm.Solve(pose, seed, options.ik);
      if (!q.ok()) {
        ok = false;
        last_failure = "approach point " + std::to_string(i) + "/" + std::to_string(n) + ": " + q.error().message;
        break;
      }
      if (i > 0 && MaxStep(q->q, seed) > max_step) {
        ok = false;
        last_failure = "approach point " + std::to_string(i) + " needs a joint jump of " +
                       Mm(MaxStep(q->q, seed) / kDeg) + " deg (configuration flip)";
        break;
      }
      if (q->manipulability < options.min_manipulability) {
        ok = false;
        last_failure = "approach point " + std::to_string(i) + " is too close to a singular pose";
        break;
      }
      min_manip = std::min(min_manip, q->manipulability);
      path.push_back(q->q);
      seed = q->q;
    }
    if (!ok) continue;
    const double cost = MaxStep(path.front(), current);  // how far the arm must travel first
    if (cost < best_cost) {
      best_cost = cost;
      ApproachPlan p = plan;
      p.approach = path;
      p.spray = path.back();
      p.retreat.assign(path.rbegin(), path.rend());
      p.base_from_tool_at_spray = Rigid3(orientation, spray_point);
      p.spin_rad = spin;
      p.min_manipulability = min_manip;
      best = p;
    }
  }
  if (!best) return MakeError(ErrorCode::kUnreachable, last_failure);
  return *best;
}

std::vector<double> AxesFromJoints(const JointAngles& q, const ArmMount& mount) {
  std::vector<double> axes(6);
  for (int i = 0; i < 6; ++i) axes[i] = (q[i] / kDeg - mount.axis_offsets_deg[i]) * mount.axis_signs[i];
  return axes;
}

JointAngles JointsFromAxes(const std::vector<double>& axes_deg, const ArmMount& mount) {
  JointAngles q{};
  for (int i = 0; i < 6 && i < static_cast<int>(axes_deg.size()); ++i) {
    q[i] = (mount.axis_signs[i] * axes_deg[i] + mount.axis_offsets_deg[i]) * kDeg;
  }
  return q;
}

Expected<std::string> JointMoveLine(const JointAngles& q, const ArmMount& mount, const ControllerProfile& controller,
                                    double feed) {
  if (controller.axes.size() != 6) return MakeError(ErrorCode::kInvalidArgument, "arm controller needs 6 axes");
  if (!(feed > 0) || !std::isfinite(feed)) return MakeError(ErrorCode::kInvalidArgument, "joint move needs a feed rate");
  const std::vector<double> axes = AxesFromJoints(q, mount);
  std::string line = "G1";
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(axes[i])) return MakeError(ErrorCode::kInvalidArgument, "joint value is not finite");
    line += controller.axes[i].letter + grbl::FormatNumber(axes[i], 3);
  }
  line += "F" + grbl::FormatNumber(feed, 1);
  return line;
}

Expected<std::vector<std::string>> ApproachProgram(const ApproachPlan& plan, const ArmMount& mount,
                                                   const ControllerProfile& controller,
                                                   const std::vector<std::string>& spray_lines, double feed) {
  std::vector<std::string> lines = {"G21G90"};
  for (const JointAngles& q : plan.approach) {
    auto line = JointMoveLine(q, mount, controller, feed);
    if (!line.ok()) return line.error();
    lines.push_back(*line);
  }
  lines.insert(lines.end(), spray_lines.begin(), spray_lines.end());
  for (size_t i = 1; i < plan.retreat.size(); ++i) {
    auto line = JointMoveLine(plan.retreat[i], mount, controller, feed);
    if (!line.ok()) return line.error();
    lines.push_back(*line);
  }
  return lines;
}

}  // namespace anthesis::robot
