// The Controller's "go to a flower": plan the gantry + arm move to the selected flower's approach
// start, show it as the planned path in the 3D view, and after the operator's confirmation run
// it on the rig: the gantry to the planned position (when the flower is out of the arm's reach
// from where the carriage stands), then the arm's joint move. Every target is checked against
// the soft limits before anything is sent, and the arm must stay clear of the flowers while the
// gantry carries it. Each phase is stepped once a frame; nothing waits on the UI thread.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "calibration/base/timing.h"
#include "gui/app/controller.h"
#include "robot/arm_kinematics.h"

namespace anthesis::gui {

namespace {

constexpr double kMoveTimeoutS = 120.0;
constexpr double kArrivedMm = 0.01;
constexpr double kArrivedDeg = 0.05;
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

}  // namespace

Expected<GotoPlanView> Controller::PlanGoto(int flower_id) const {
  Stopwatch clock;
  auto arm = PlanningArm();
  if (!arm.ok()) return arm.error();
  const robot::RigProfile& profile = *state_.rig.profile;
  const robot::ArmMount& mount = *profile.arm;
  const LocatedFlower* target = nullptr;
  for (const auto& f : state_.pair.flowers) {
    if (f.located && f.id == flower_id) target = &f;
  }
  if (target == nullptr) return MakeError(ErrorCode::kNotFound, "no located flower #" + std::to_string(flower_id));
  const robot::ControllerProfile* gantry_profile = profile.FindController("gantry");
  const ControllerView* gantry = state_.rig.Find("gantry");

  GotoPlanView plan;
  plan.flower_id = flower_id;
  for (const auto& axis : gantry ? gantry->axes : std::vector<AxisView>{}) plan.gantry_from[axis.letter] = axis.position;
  const robot::JointAngles joints = CurrentArmJoints();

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
        for (const auto& f : state_.pair.flowers) {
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
    auto approach = PlanFlowerApproachAt(flower_id, candidate, joints);
    if (!approach.ok()) {
      if (first_reason.empty()) first_reason = approach.error().message;
      continue;
    }
    auto controller = ControllerProfile(mount.controller);
    if (!controller.ok()) return controller.error();
    auto line = robot::JointMoveLine(approach->approach.front(), mount, **controller, state_.settings.jog_feed_deg_min);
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

Status Controller::Handle(const actions::PlanGoto& a) {
  const int id = a.id >= 0 ? a.id : state_.selection.flower_id;
  if (id < 0) return MakeError(ErrorCode::kInvalidArgument, "select a flower first");
  if (goto_.phase != GotoRun::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a move to a flower is running");
  auto plan = PlanGoto(id);
  if (!plan.ok()) {
    state_.goto_plan = GotoPlanView{};
    state_.goto_plan.flower_id = id;
    state_.goto_plan.reason = plan.error().message;
    state_.goto_plan.phase = "failed";
    RefreshSceneFlowers();
    return plan.error();
  }
  state_.goto_plan = *plan;
  if (state_.selection.flower_id != id) state_.selection.flower_id = id;
  RefreshSceneFlowers();
  return Status::Ok();
}

Status Controller::Handle(const actions::GoToFlower& a) {
  const int id = a.id >= 0 ? a.id : state_.selection.flower_id;
  if (id < 0) return MakeError(ErrorCode::kInvalidArgument, "select a flower first");
  if (goto_.phase != GotoRun::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a move to a flower is running");
  // The plan is shown first (the dialog shows it); only a confirmed request moves anything.
  ANTHESIS_RETURN_IF_ERROR(Handle(actions::PlanGoto{id}));
  if (!a.confirmed) return MakeError(ErrorCode::kFailedPrecondition, "the move to flower #" + std::to_string(id) + " was not confirmed");
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  if (!state_.rig.profile || !state_.rig.profile->arm) return MakeError(ErrorCode::kUnsupported, "this rig has no arm");
  ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (pair_.phase != PairCapture::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a view pair is being taken");
  if (!jogs_held_.empty()) return MakeError(ErrorCode::kFailedPrecondition, "release the jog first");
  const robot::ArmMount& mount = *state_.rig.profile->arm;
  auto arm_client = ConnectedClient(mount.controller);
  if (!arm_client.ok()) return arm_client.error();
  const ControllerView* arm_view = state_.rig.Find(mount.controller);
  if (arm_view == nullptr || arm_view->state != "Idle") {
    return MakeError(ErrorCode::kFailedPrecondition, "the arm must be Idle (home or unlock it first)");
  }
  const GotoPlanView& plan = state_.goto_plan;
  if (plan.gantry_moves) {
    auto gantry_client = ConnectedClient("gantry");
    if (!gantry_client.ok()) return MakeError(ErrorCode::kFailedPrecondition, "the flower needs a gantry move: " + gantry_client.error().message);
    const ControllerView* gantry = state_.rig.Find("gantry");
    if (gantry == nullptr || gantry->state != "Idle") return MakeError(ErrorCode::kFailedPrecondition, "the gantry must be Idle");
    if (!gantry->homed && !gantry->position_trusted) return MakeError(ErrorCode::kFailedPrecondition, "home the gantry first");
    goto_.move = (*gantry_client)->MoveTo(plan.gantry_to);
    goto_.phase = GotoRun::Phase::kGantry;
    state_.goto_plan.phase = "gantry";
  } else {
    goto_.move = (*arm_client)->Send(plan.arm_line);
    goto_.phase = GotoRun::Phase::kArm;
    state_.goto_plan.phase = "arm";
  }
  goto_.phase_started_s = state_.clock_s;
  state_.Notify(Severity::kInfo, "to the approach start of flower #" + std::to_string(id) + (plan.gantry_moves ? ": gantry, then arm (" : ": arm (") +
                                     plan.arm_line + ")", false);
  return Status::Ok();
}

void Controller::FailGoto(const std::string& why) {
  goto_ = GotoRun{};
  state_.goto_plan.phase = "failed";
  state_.goto_plan.error = why;
  state_.Notify(Severity::kError, "go to flower: " + why);
}

void Controller::UpdateGoto() {
  if (goto_.phase == GotoRun::Phase::kIdle) return;
  if (state_.rig.stopped) return FailGoto("stopped by STOP");
  const double waited = state_.clock_s - goto_.phase_started_s;
  if (waited > kMoveTimeoutS) return FailGoto("the move did not finish in time");
  if (!goto_.move || goto_.move->wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  const robot::CommandResult& result = goto_.move->get();
  if (!result.ok) return FailGoto("the " + std::string(goto_.phase == GotoRun::Phase::kGantry ? "gantry" : "arm") + " move failed: " + result.Describe());
  const GotoPlanView& plan = state_.goto_plan;
  if (goto_.phase == GotoRun::Phase::kGantry) {
    const ControllerView* gantry = state_.rig.Find("gantry");
    if (gantry == nullptr || gantry->state != "Idle") return;
    for (const auto& axis : gantry->axes) {
      if (auto it = plan.gantry_to.find(axis.letter); it != plan.gantry_to.end() && std::abs(axis.position - it->second) > kArrivedMm) return;
    }
    // Arrived: the arm's move was planned for this position and the joints it started from.
    const robot::ArmMount& mount = *state_.rig.profile->arm;
    auto arm_client = ConnectedClient(mount.controller);
    if (!arm_client.ok()) return FailGoto(arm_client.error().message);
    goto_.move = (*arm_client)->Send(plan.arm_line);
    goto_.phase = GotoRun::Phase::kArm;
    goto_.phase_started_s = state_.clock_s;
    state_.goto_plan.phase = "arm";
    return;
  }
  // The arm's ok comes when the line is queued: done once Idle at the planned joints.
  const ControllerView* arm_view = state_.rig.Find(state_.rig.profile->arm->controller);
  if (arm_view == nullptr || arm_view->state != "Idle") return;
  for (size_t i = 0; i < 6; ++i) {
    if (std::abs(state_.rig.arm_joints_deg[i] - plan.arm_joints_deg[i]) > kArrivedDeg) return;
  }
  goto_ = GotoRun{};
  state_.goto_plan.phase = "done";
  state_.Notify(Severity::kInfo, "at the approach start of flower #" + std::to_string(plan.flower_id), false);
}

}  // namespace anthesis::gui
