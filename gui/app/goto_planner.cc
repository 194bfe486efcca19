#include "gui/app/goto_planner.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibration/base/timing.h"

namespace anthesis::gui {

namespace {

constexpr double kSweepStepMm = 10.0;
// Gantry positions tried around the one that puts the flower straight in front of the arm.
constexpr double kCandidateOffsetsMm[] = {0.0, 40.0, -40.0, 80.0, -80.0, 120.0, -120.0, 160.0, -160.0};

double Distance(const std::map<char, double>& a, const std::map<char, double>& b) {
  double sum = 0.0;
  for (const auto& [axis, value] : a) {
    auto it = b.find(axis);
    if (it != b.end()) sum += (value - it->second) * (value - it->second);
  }
  return std::sqrt(sum);
}

bool SamePosition(const std::map<char, double>& a, const std::map<char, double>& b) { return Distance(a, b) < 1e-6; }

robot::FlowerTarget TargetInCarriage(const LocatedFlower& f, const Rigid3& carriage_from_gantry) {
  robot::FlowerTarget t;
  t.pistil_mm = carriage_from_gantry * f.pistil;
  t.growth_axis = (carriage_from_gantry.RotationMatrix() * f.growth_axis).normalized();
  t.radius_mm = f.radius_mm;
  return t;
}

}  // namespace

bool PlanningInputs::SameAs(const PlanningInputs& other) const {
  if (profile != other.profile || gantry != other.gantry || joints != other.joints ||
      arm_feed_deg_min != other.arm_feed_deg_min || flowers.size() != other.flowers.size()) {
    return false;
  }
  for (size_t i = 0; i < flowers.size(); ++i) {
    const LocatedFlower& a = flowers[i];
    const LocatedFlower& b = other.flowers[i];
    if (a.id != b.id || a.located != b.located || a.pistil != b.pistil || a.growth_axis != b.growth_axis ||
        a.radius_mm != b.radius_mm) {
      return false;
    }
  }
  return true;
}

Expected<robot::ArmKinematics> PlanningArm(const robot::RigProfile& profile) {
  if (!profile.arm || !profile.pollination) {
    return MakeError(ErrorCode::kUnsupported, "this rig has no arm to plan an approach with");
  }
  return robot::ArmKinematics::Create(profile.arm->arm);
}

Expected<robot::ApproachPlan> PlanFlowerApproachAt(const PlanningInputs& inputs, int flower_id,
                                                   const AxisPositions& position) {
  if (!inputs.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  const robot::RigProfile& profile = *inputs.profile;
  auto arm = PlanningArm(profile);
  if (!arm.ok()) return arm.error();
  const robot::ArmMount& mount = *profile.arm;
  const Rigid3 carriage_from_gantry = GantryFromCarriage(position).Inverse();
  const LocatedFlower* target = nullptr;
  std::vector<robot::FlowerTarget> others;
  for (const auto& f : inputs.flowers) {
    if (!f.located) continue;
    if (f.id == flower_id) {
      target = &f;
    } else {
      others.push_back(robot::FlowerInBase(TargetInCarriage(f, carriage_from_gantry), mount.carriage_from_base));
    }
  }
  if (target == nullptr) return MakeError(ErrorCode::kNotFound, "no located flower #" + std::to_string(flower_id));
  const robot::FlowerTarget in_base =
      robot::FlowerInBase(TargetInCarriage(*target, carriage_from_gantry), mount.carriage_from_base);
  return robot::PlanApproach(*arm, in_base, others, inputs.joints,
                             robot::ApproachOptions::FromProfile(*profile.pollination));
}

Expected<GotoPlanView> PlanGotoMove(const PlanningInputs& inputs, int flower_id) {
  Stopwatch clock;
  if (!inputs.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  const robot::RigProfile& profile = *inputs.profile;
  auto arm = PlanningArm(profile);
  if (!arm.ok()) return arm.error();
  const robot::ArmMount& mount = *profile.arm;
  const LocatedFlower* target = nullptr;
  for (const auto& f : inputs.flowers) {
    if (f.located && f.id == flower_id) target = &f;
  }
  if (target == nullptr) return MakeError(ErrorCode::kNotFound, "no located flower #" + std::to_string(flower_id));
  const robot::ControllerProfile* gantry_profile = profile.FindController("gantry");

  GotoPlanView plan;
  plan.flower_id = flower_id;
  plan.gantry_from = inputs.gantry;
  const robot::JointAngles& joints = inputs.joints;

  // Candidates: where the carriage stands, then the position that puts the flower in front of
  // the arm's base along each gantry axis, and steps around it; all inside the soft limits.
  std::vector<std::map<char, double>> candidates = {plan.gantry_from};
  if (gantry_profile != nullptr) {
    const Rigid3 gantry_from_base = GantryFromCarriage(plan.gantry_from) * mount.carriage_from_base;
    const Eigen::Vector3d shift = target->pistil - gantry_from_base.translation;
    for (double offset : kCandidateOffsetsMm) {
      std::map<char, double> c = plan.gantry_from;
      bool inside = true;
      for (const robot::AxisProfile& axis : gantry_profile->axes) {
        const int k = axis.letter == 'X' ? 0 : axis.letter == 'Y' ? 1 : axis.letter == 'Z' ? 2 : -1;
        if (k < 0 || k == 2) continue;  // along X and Y only: Z keeps the arm's height over the bed
        const double wanted = c[axis.letter] + shift(k) + offset;
        inside = inside && wanted >= axis.min && wanted <= axis.max;
        c[axis.letter] = std::clamp(wanted, axis.min, axis.max);
      }
      if (!inside && offset != 0.0) continue;
      if (std::none_of(candidates.begin(), candidates.end(), [&](const auto& d) { return SamePosition(c, d); })) {
        candidates.push_back(c);
      }
    }
  }
  // The arm at its current joints, carried along the gantry move: its joints and tool point
  // must stay clear of every located flower (corolla + clearance).
  const double clearance = profile.pollination->clearance_mm;
  std::vector<Eigen::Vector3d> arm_points;
  for (const auto& p : arm->JointOrigins(joints)) arm_points.push_back(mount.carriage_from_base * p);
  const Eigen::Vector3d tool_in_carriage = mount.carriage_from_base * arm->Forward(joints).translation;
  arm_points.push_back(tool_in_carriage);
  auto sweep_clearance = [&](const std::map<char, double>& to, int* closest) {
    const double length = Distance(plan.gantry_from, to);
    const int steps = std::max(1, static_cast<int>(std::ceil(length / kSweepStepMm)));
    double best = 1e9;
    for (int s = 0; s <= steps; ++s) {
      std::map<char, double> at = plan.gantry_from;
      for (auto& [axis, value] : at) value += (to.at(axis) - value) * s / steps;
      const Rigid3 gantry_from_carriage = GantryFromCarriage(at);
      for (const auto& p : arm_points) {
        for (const auto& f : inputs.flowers) {
          if (!f.located) continue;
          const double d = (gantry_from_carriage * p - f.pistil).norm() - f.radius_mm;
          if (d < best) {
            best = d;
            *closest = f.id;
          }
        }
      }
    }
    return best;
  };

  std::string first_reason;
  for (const auto& candidate : candidates) {
    const bool moves = !SamePosition(candidate, plan.gantry_from);
    int closest = -1;
    const double sweep = moves ? sweep_clearance(candidate, &closest) : 1e9;
    if (moves && sweep < clearance) {
      if (first_reason.empty()) {
        char why[200];
        std::snprintf(why, sizeof(why), "the arm would pass %.0f mm from flower #%d while the gantry moves (clearance %.0f mm): home the arm first",
                      sweep, closest, clearance);
        first_reason = why;
      }
      continue;
    }
    auto approach = PlanFlowerApproachAt(inputs, flower_id, candidate);
    if (!approach.ok()) {
      if (first_reason.empty()) first_reason = approach.error().message;
      continue;
    }
    const robot::ControllerProfile* controller = profile.FindController(mount.controller);
    if (controller == nullptr) return MakeError(ErrorCode::kNotFound, "the rig has no controller '" + mount.controller + "'");
    auto line = robot::JointMoveLine(approach->approach.front(), mount, *controller, inputs.arm_feed_deg_min);
    if (!line.ok()) {
      if (first_reason.empty()) first_reason = line.error().message;
      continue;
    }
    plan.ok = true;
    plan.gantry_to = candidate;
    plan.gantry_moves = moves;
    plan.arm_line = *line;
    for (size_t i = 0; i < 6; ++i) plan.arm_joints_deg[i] = approach->approach.front()[i] * 180.0 / M_PI;
    plan.min_clearance_mm = std::min(approach->min_clearance_mm, 1e6);
    plan.arm_sweep_clearance_mm = std::min(sweep, 1e6);
    // The tool tip: now, after the gantry move, then along the approach to the standoff.
    plan.path.push_back(GantryFromCarriage(plan.gantry_from) * tool_in_carriage);
    const Rigid3 gantry_from_base = GantryFromCarriage(candidate) * mount.carriage_from_base;
    if (moves) plan.path.push_back(GantryFromCarriage(candidate) * tool_in_carriage);
    for (const auto& q : approach->approach) plan.path.push_back(gantry_from_base * arm->Forward(q).translation);
    plan.phase = "planned";
    plan.plan_ms = clock.ElapsedMs();
    return plan;
  }
  return MakeError(ErrorCode::kUnreachable, "flower #" + std::to_string(flower_id) + " is out of reach from every gantry position tried" +
                                                (first_reason.empty() ? "" : ": " + first_reason));
}

}  // namespace anthesis::gui
