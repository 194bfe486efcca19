// The Controller's "go to a flower": plan the gantry + arm move to the selected flower's approach
// start, show it as the planned path in the 3D view, and after the operator's confirmation run
// it on the rig: the gantry to the planned position (when the flower is out of the arm's reach
// from where the carriage stands), then the arm's joint move. Every target is checked against
// the soft limits before anything is sent, and the arm must stay clear of the flowers while the
// gantry carries it. Each phase is stepped once a frame; nothing waits on the UI thread.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "gui/app/controller.h"
#include "gui/app/goto_planner.h"

namespace anthesis::gui {

namespace {

constexpr double kMoveTimeoutS = 120.0;
constexpr double kArrivedMm = 0.01;
constexpr double kArrivedDeg = 0.05;
constexpr const char* kPlanTask = "Plan go-to";

}  // namespace

PlanningInputs Controller::CurrentPlanningInputs() const {
  PlanningInputs inputs;
  inputs.profile = state_.rig.profile;
  inputs.flowers = state_.pair.flowers;
  if (const ControllerView* gantry = state_.rig.Find("gantry")) {
    for (const auto& axis : gantry->axes) inputs.gantry[axis.letter] = axis.position;
  }
  inputs.joints = CurrentArmJoints();
  inputs.arm_feed_deg_min = state_.settings.jog_feed_deg_min;
  return inputs;
}

Status Controller::StartGotoPlanning(int flower_id, bool then_move) {
  if (tasks_.AnyRunning(kPlanTask)) return MakeError(ErrorCode::kFailedPrecondition, "a move to a flower is being planned");
  PlanningInputs inputs = CurrentPlanningInputs();
  // The cheap refusals at once; the search over gantry positions and IK on a worker.
  if (!inputs.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  if (auto arm = PlanningArm(*inputs.profile); !arm.ok()) return arm.error();
  if (std::none_of(inputs.flowers.begin(), inputs.flowers.end(), [&](const auto& f) { return f.located && f.id == flower_id; })) {
    return MakeError(ErrorCode::kNotFound, "no located flower #" + std::to_string(flower_id));
  }
  state_.goto_plan = GotoPlanView{};
  state_.goto_plan.flower_id = flower_id;
  state_.goto_plan.phase = "planning";
  if (state_.selection.flower_id != flower_id) state_.selection.flower_id = flower_id;
  tasks_.Start(kPlanTask, [this, inputs = std::move(inputs), flower_id, then_move](const Progress&) -> Expected<StateUpdate> {
    auto plan = std::make_shared<Expected<GotoPlanView>>(PlanGotoMove(inputs, flower_id));
    return StateUpdate([this, plan, inputs, flower_id, then_move](AppState&) {
      AdoptGotoPlan(*plan, inputs, flower_id, then_move);
    });
  }, false);
  return Status::Ok();
}

void Controller::AdoptGotoPlan(const Expected<GotoPlanView>& plan, const PlanningInputs& inputs, int flower_id,
                               bool then_move) {
  if (goto_.phase != GotoRun::Phase::kIdle) return;  // a move started meanwhile: keep its plan
  if (!plan.ok()) {
    state_.goto_plan = GotoPlanView{};
    state_.goto_plan.flower_id = flower_id;
    state_.goto_plan.reason = plan.error().message;
    state_.goto_plan.phase = "failed";
    RefreshSceneFlowers();
    state_.Notify(Severity::kWarning, "go to flower #" + std::to_string(flower_id) + ": " + plan.error().message);
    return;
  }
  state_.goto_plan = *plan;
  goto_plan_inputs_ = inputs;
  RefreshSceneFlowers();
  if (!then_move) return;
  if (!inputs.SameAs(CurrentPlanningInputs())) {
    state_.Notify(Severity::kError, "go to flower #" + std::to_string(flower_id) + ": the rig or the flowers changed while planning: plan again");
    return;
  }
  const Status started = StartGotoMove();
  if (!started.ok()) state_.Notify(Severity::kError, "go to flower #" + std::to_string(flower_id) + ": " + started.error().message);
}

bool Controller::GotoPlanIsCurrent(int flower_id) const {
  const GotoPlanView& plan = state_.goto_plan;
  return plan.ok && plan.phase == "planned" && plan.flower_id == flower_id && goto_plan_inputs_ &&
         goto_plan_inputs_->SameAs(CurrentPlanningInputs());
}

Status Controller::Handle(const actions::PlanGoto& a) {
  const int id = a.id >= 0 ? a.id : state_.selection.flower_id;
  if (id < 0) return MakeError(ErrorCode::kInvalidArgument, "select a flower first");
  if (goto_.phase != GotoRun::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a move to a flower is running");
  return StartGotoPlanning(id, false);
}

Status Controller::GotoPreconditions() {
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  if (!state_.rig.profile || !state_.rig.profile->arm) return MakeError(ErrorCode::kUnsupported, "this rig has no arm");
  ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  ANTHESIS_RETURN_IF_ERROR(RequireArmFree());
  if (pair_.phase != PairCapture::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a view pair is being taken");
  if (!jogs_held_.empty()) return MakeError(ErrorCode::kFailedPrecondition, "release the jog first");
  const robot::ArmMount& mount = *state_.rig.profile->arm;
  auto arm_client = ConnectedClient(mount.controller);
  if (!arm_client.ok()) return arm_client.error();
  const ControllerView* arm_view = state_.rig.Find(mount.controller);
  if (arm_view == nullptr || arm_view->state != "Idle") {
    return MakeError(ErrorCode::kFailedPrecondition, "the arm must be Idle (home or unlock it first)");
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::GoToFlower& a) {
  const int id = a.id >= 0 ? a.id : state_.selection.flower_id;
  if (id < 0) return MakeError(ErrorCode::kInvalidArgument, "select a flower first");
  if (goto_.phase != GotoRun::Phase::kIdle) return MakeError(ErrorCode::kFailedPrecondition, "a move to a flower is running");
  // The plan is shown first (the dialog shows it); only a confirmed request moves anything.
  const bool current = GotoPlanIsCurrent(id);
  if (!a.confirmed) {
    if (!current) ANTHESIS_RETURN_IF_ERROR(StartGotoPlanning(id, false));
    return MakeError(ErrorCode::kFailedPrecondition, "the move to flower #" + std::to_string(id) + " was not confirmed");
  }
  ANTHESIS_RETURN_IF_ERROR(GotoPreconditions());
  if (current) return StartGotoMove();
  // Confirmed on a plan made from another pose: plan again and move once planned (a failed
  // plan or a refused move becomes a notice).
  return StartGotoPlanning(id, true);
}

Status Controller::StartGotoMove() {
  ANTHESIS_RETURN_IF_ERROR(GotoPreconditions());
  const robot::ArmMount& mount = *state_.rig.profile->arm;
  auto arm_client = ConnectedClient(mount.controller);
  if (!arm_client.ok()) return arm_client.error();
  const GotoPlanView& plan = state_.goto_plan;
  const int id = plan.flower_id;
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
