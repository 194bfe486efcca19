// The Controller's machine actions and the machine part of its per-frame update: GRBL client
// snapshots into the RigState, jog heartbeats, alarms and lost links as notices, and the 3D
// scene's pose from the reported positions.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "gui/app/arm_board.h"
#include "gui/app/controller.h"
#include "robot/arm_kinematics.h"
#include "gui/app/rig_geometry.h"

namespace anthesis::gui {

namespace {

std::string LinkText(robot::LinkState link) {
  switch (link) {
    case robot::LinkState::kConnecting: return "Connecting";
    case robot::LinkState::kReady: return "Ready";
    case robot::LinkState::kUnresponsive: return "Unresponsive";
    case robot::LinkState::kLost: return "Lost";
    case robot::LinkState::kFailed: return "Failed";
    case robot::LinkState::kClosed: return "Disconnected";
  }
  return "Disconnected";
}

std::string FormatNumber(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.4g", value);
  return text;
}

// An end-effector line template with its {parameters} filled in.
Expected<std::string> ExpandTemplate(const std::string& line, const std::map<std::string, double>& parameters) {
  std::string out;
  for (size_t i = 0; i < line.size(); ++i) {
    if (line[i] != '{') {
      out += line[i];
      continue;
    }
    const size_t close = line.find('}', i);
    if (close == std::string::npos) return MakeError(ErrorCode::kParseError, "unclosed '{' in '" + line + "'");
    const std::string name = line.substr(i + 1, close - i - 1);
    const auto it = parameters.find(name);
    if (it == parameters.end()) {
      return MakeError(ErrorCode::kNotFound, "end-effector parameter '" + name + "' is not in the rig profile");
    }
    out += FormatNumber(it->second);
    i = close;
  }
  return out;
}

}  // namespace

std::optional<std::vector<Eigen::Vector3d>> Controller::ArmPointsInCarriage() const {
  if (!state_.rig.profile || !state_.rig.profile->arm) return std::nullopt;
  const robot::ArmMount& mount = *state_.rig.profile->arm;
  auto arm = robot::ArmKinematics::Create(mount.arm);
  if (!arm.ok()) return std::nullopt;
  const robot::JointAngles q = CurrentArmJoints();
  std::vector<Eigen::Vector3d> points;
  for (const auto& p : arm->JointOrigins(q)) points.push_back(mount.carriage_from_base * p);
  points.push_back(mount.carriage_from_base * arm->Forward(q).translation);  // the tool point
  return points;
}

robot::JointAngles Controller::CurrentArmJoints() const {
  robot::JointAngles q{};
  for (size_t i = 0; i < q.size(); ++i) q[i] = state_.rig.arm_joints_deg[i] * M_PI / 180.0;
  return q;
}

Expected<const robot::ControllerProfile*> Controller::ControllerProfile(const std::string& name) const {
  if (!state_.rig.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile is loaded");
  if (const auto* c = state_.rig.profile->FindController(name)) return c;
  std::string known;
  for (const auto& c : state_.rig.profile->controllers) known += (known.empty() ? "" : ", ") + c.name;
  return MakeError(ErrorCode::kNotFound, "the rig has no controller '" + name + "' (" + known + ")");
}

Expected<robot::GrblClient*> Controller::ConnectedClient(const std::string& name) {
  auto profile = ControllerProfile(name);
  if (!profile.ok()) return profile.error();
  robot::GrblClient* client = services_.machine.Client(name);
  if (client == nullptr) return MakeError(ErrorCode::kFailedPrecondition, name + " is not connected");
  return client;
}

Expected<std::vector<std::string>> Controller::Addressed(const std::string& name, bool connected_only) {
  if (name != "all") {
    if (connected_only) {
      auto client = ConnectedClient(name);
      if (!client.ok()) return client.error();
    } else {
      auto profile = ControllerProfile(name);
      if (!profile.ok()) return profile.error();
    }
    return std::vector<std::string>{name};
  }
  std::vector<std::string> names = services_.machine.ConnectedControllers();
  if (connected_only && names.empty()) return MakeError(ErrorCode::kFailedPrecondition, "no controller is connected");
  return names;
}

double Controller::JogFeed(const robot::ControllerProfile& controller, char axis, double requested) const {
  if (requested > 0.0) return requested;
  const robot::AxisProfile* a = controller.FindAxis(axis);
  const bool degrees = a != nullptr && a->units == robot::AxisUnits::kDegrees;
  return degrees ? state_.settings.jog_feed_deg_min : state_.settings.jog_feed_mm_min;
}

Status Controller::Handle(const actions::ConnectMachine& a) {
  auto profile = ControllerProfile(a.controller);
  if (!profile.ok()) return profile.error();
  std::string port = a.port;
  if (port.empty()) port = services_.machine.EmulatorPort(a.controller);
  if (port.empty()) port = (*profile)->port;
  if (port == "sim") {
    return MakeError(ErrorCode::kFailedPrecondition, a.controller + " is simulated but its emulator is not running");
  }
  const Status connected = services_.machine.Connect(**profile, port);
  if (!connected.ok()) return connected;
  jogs_held_.erase(a.controller);
  reported_link_.erase(a.controller);
  if (ControllerView* view = state_.rig.Find(a.controller)) {
    view->port = port;
    view->connecting = true;
  }
  state_.Notify(Severity::kInfo, "connecting " + a.controller + " on " + port, false);
  return Status::Ok();
}

Status Controller::Handle(const actions::DisconnectMachine& a) {
  auto names = Addressed(a.controller, false);
  if (!names.ok()) return names.error();
  for (const auto& name : *names) {
    jogs_held_.erase(name);
    services_.machine.Disconnect(name);
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::HomeMachine& a) {
  if (a.controller == "gantry") ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (a.controller != "gantry") ANTHESIS_RETURN_IF_ERROR(RequireArmFree());
  auto client = ConnectedClient(a.controller);
  if (!client.ok()) return client.error();
  services_.machine.Track(a.controller, "home", (*client)->Home());
  return Status::Ok();
}

Status Controller::Handle(const actions::UnlockMachine& a) {
  auto client = ConnectedClient(a.controller);
  if (!client.ok()) return client.error();
  services_.machine.Track(a.controller, "unlock", (*client)->Unlock());
  return Status::Ok();
}

Status Controller::Handle(const actions::FeedHold& a) {
  auto names = Addressed(a.controller, true);
  if (!names.ok()) return names.error();
  for (const auto& name : *names) services_.machine.Client(name)->FeedHold();
  return Status::Ok();
}

Status Controller::Handle(const actions::ResumeMachine& a) {
  auto names = Addressed(a.controller, true);
  if (!names.ok()) return names.error();
  for (const auto& name : *names) services_.machine.Client(name)->CycleStart();
  if (a.controller == "all") state_.rig.stopped = false;
  return Status::Ok();
}

Status Controller::Handle(const actions::SoftReset& a) {
  auto names = Addressed(a.controller, true);
  if (!names.ok()) return names.error();
  for (const auto& name : *names) {
    jogs_held_.erase(name);
    services_.machine.Client(name)->SoftReset();
  }
  if (a.controller == "all") state_.rig.stopped = false;
  return Status::Ok();
}

Status Controller::Handle(const actions::JogStep& a) {
  if (a.controller == "gantry") ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (a.controller != "gantry") ANTHESIS_RETURN_IF_ERROR(RequireArmFree());
  if (a.axis.size() != 1) return MakeError(ErrorCode::kInvalidArgument, "axis must be one letter, got '" + a.axis + "'");
  auto profile = ControllerProfile(a.controller);
  if (!profile.ok()) return profile.error();
  const char axis = static_cast<char>(std::toupper(static_cast<unsigned char>(a.axis[0])));
  if ((*profile)->FindAxis(axis) == nullptr) {
    return MakeError(ErrorCode::kInvalidArgument, a.controller + " has no axis " + std::string(1, axis));
  }
  if (a.distance == 0.0) return MakeError(ErrorCode::kInvalidArgument, "a step jog needs a non-zero distance");
  auto client = ConnectedClient(a.controller);
  if (!client.ok()) return client.error();
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  const double feed = JogFeed(**profile, axis, a.feed);
  services_.machine.Track(a.controller, "jog " + std::string(1, axis) + FormatNumber(a.distance),
                          (*client)->JogStep({{axis, a.distance}}, feed));
  return Status::Ok();
}

Status Controller::Handle(const actions::JogStart& a) {
  if (a.controller == "gantry") ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (a.controller != "gantry") ANTHESIS_RETURN_IF_ERROR(RequireArmFree());
  if (a.axis.size() != 1) return MakeError(ErrorCode::kInvalidArgument, "axis must be one letter, got '" + a.axis + "'");
  if (a.direction == 0.0) return MakeError(ErrorCode::kInvalidArgument, "direction must be +1 or -1");
  auto profile = ControllerProfile(a.controller);
  if (!profile.ok()) return profile.error();
  const char axis = static_cast<char>(std::toupper(static_cast<unsigned char>(a.axis[0])));
  if ((*profile)->FindAxis(axis) == nullptr) {
    return MakeError(ErrorCode::kInvalidArgument, a.controller + " has no axis " + std::string(1, axis));
  }
  auto client = ConnectedClient(a.controller);
  if (!client.ok()) return client.error();
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  const Status started = (*client)->JogStart({{axis, a.direction > 0 ? 1.0 : -1.0}}, JogFeed(**profile, axis, a.feed));
  if (!started.ok()) return started;
  jogs_held_.insert(a.controller);
  return Status::Ok();
}

Status Controller::Handle(const actions::JogStop& a) {
  // Always accepted: releasing a key must never fail, even when nothing was jogging.
  for (const auto& name : services_.machine.ConnectedControllers()) {
    if (a.controller != "all" && a.controller != name) continue;
    if (jogs_held_.erase(name) > 0 || services_.machine.Client(name)->Snapshot().jogging) {
      services_.machine.Client(name)->JogStop();
    }
  }
  return Status::Ok();
}

Status Controller::Handle(const actions::StopAll&) {
  jogs_held_.clear();
  for (const auto& name : services_.machine.ConnectedControllers()) {
    robot::GrblClient* client = services_.machine.Client(name);
    client->JogStop();
    client->FeedHold();
  }
  state_.rig.stopped = true;
  state_.Notify(Severity::kWarning, "STOP: every controller is held; Resume continues, Reset aborts");
  return Status::Ok();
}

Status Controller::Handle(const actions::SendLine& a) {
  if (a.controller == "gantry") ANTHESIS_RETURN_IF_ERROR(RequireGantryFree());
  if (a.controller != "gantry") ANTHESIS_RETURN_IF_ERROR(RequireArmFree());
  auto client = ConnectedClient(a.controller);
  if (!client.ok()) return client.error();
  services_.machine.Track(a.controller, "'" + a.line + "'", (*client)->Send(a.line));
  return Status::Ok();
}

Status Controller::Handle(const actions::TrustPosition& a) {
  auto client = ConnectedClient(a.controller);
  if (!client.ok()) return client.error();
  (*client)->TrustPosition();
  state_.Notify(Severity::kWarning, a.controller + ": position trusted without homing (operator's word)", false);
  return Status::Ok();
}

Status Controller::Handle(const actions::EndEffector& a) {
  if (!state_.rig.profile || !state_.rig.profile->end_effector) {
    return MakeError(ErrorCode::kFailedPrecondition, "this rig has no end-effector");
  }
  const robot::EndEffectorProfile& effector = *state_.rig.profile->end_effector;
  std::vector<std::string> action_names;
  if (effector.actions.count(a.name)) {
    action_names = {a.name};
  } else if (auto it = effector.sequences.find(a.name); it != effector.sequences.end()) {
    action_names = it->second;
  } else {
    std::string known;
    for (const auto& [name, lines] : effector.actions) known += (known.empty() ? "" : ", ") + name;
    for (const auto& [name, steps] : effector.sequences) known += ", " + name;
    return MakeError(ErrorCode::kNotFound, "no end-effector action '" + a.name + "' (" + known + ")");
  }
  auto client = ConnectedClient(effector.controller);
  if (!client.ok()) return client.error();
  if (state_.rig.stopped) return MakeError(ErrorCode::kFailedPrecondition, "STOP is active: resume or reset first");
  // Expand everything first: a bad template sends nothing at all.
  std::vector<std::string> lines;
  for (const auto& action : action_names) {
    const auto it = effector.actions.find(action);
    if (it == effector.actions.end()) return MakeError(ErrorCode::kNotFound, "sequence step '" + action + "' is not an action");
    for (const auto& line : it->second) {
      auto expanded = ExpandTemplate(line, effector.parameters);
      if (!expanded.ok()) return expanded.error();
      lines.push_back(*expanded);
    }
  }
  for (const auto& line : lines) {
    services_.machine.Track(effector.controller, a.name + ": " + line, (*client)->Send(line));
  }
  state_.Notify(Severity::kInfo, "end-effector " + a.name + " (" + std::to_string(lines.size()) + " lines)", false);
  return Status::Ok();
}

Status Controller::Handle(const actions::WindowFocus& a) {
  state_.window_focused = a.focused;
  if (!a.focused && !jogs_held_.empty()) {
    // The dead-man: a jog never outlives the operator's attention.
    for (const auto& name : jogs_held_) {
      if (robot::GrblClient* client = services_.machine.Client(name)) client->JogStop();
    }
    jogs_held_.clear();
    state_.Notify(Severity::kWarning, "jog stopped: the window lost the focus");
  }
  return Status::Ok();
}

void Controller::UpdateMachine() {
  if (state_.clock_s - ports_listed_at_s_ > 2.0 || state_.rig.ports.empty()) {
    ports_listed_at_s_ = state_.clock_s;
    state_.rig.ports = services_.machine.ListPorts();
  }
  for (const auto& outcome : services_.machine.Poll()) {
    if (outcome.ok) {
      if (outcome.what == "home" || outcome.what == "unlock") {
        state_.Notify(Severity::kInfo, outcome.controller + ": " + outcome.what + " done", false);
      }
    } else {
      state_.Notify(Severity::kError, outcome.controller + " " + outcome.what + ": " + outcome.message);
    }
  }
  uint64_t status_total = 0;
  AxisPositions gantry_position;
  bool have_gantry = false;
  for (ControllerView& view : state_.rig.controllers) {
    robot::GrblClient* client = services_.machine.Client(view.name);
    const std::string emulator_port = services_.machine.EmulatorPort(view.name);
    if (client == nullptr) {
      view.connected = false;
      view.connecting = false;
      view.state = "Disconnected";
      view.jogging = false;
      if (!emulator_port.empty()) view.port = emulator_port;
      continue;
    }
    const robot::MachineSnapshot snap = client->Snapshot();
    if (jogs_held_.count(view.name) && !snap.jogging) {
      // The client ended a jog the operator still holds (a feed hold, a missed heartbeat after a
      // stall, an increment the controller refused, an alarm, a lost link): say so once, with
      // the controller's newest message, and stop confirming a jog that no longer runs.
      jogs_held_.erase(view.name);
      state_.Notify(Severity::kWarning, view.name + " jog stopped while held" +
                                            (snap.messages.empty() ? std::string() : ": " + snap.messages.back()));
    }
    if (jogs_held_.count(view.name)) client->JogHeartbeat();
    view.connected = snap.link == robot::LinkState::kReady;
    view.connecting = snap.link == robot::LinkState::kConnecting;
    view.state = view.connected && snap.state != robot::grbl::MachineState::kUnknown
                     ? robot::grbl::MachineStateName(snap.state)
                     : LinkText(snap.link);
    view.version = snap.firmware;
    view.homed = snap.homed;
    view.alarm_code = snap.alarm;
    view.alarm_text = snap.alarm ? snap.alarm_text : "";
    view.alarm_remedy = snap.alarm ? AlarmRemedy(snap.alarm, snap.reset_required) : "";
    if (snap.alarm == 0 && snap.state == robot::grbl::MachineState::kAlarm) {
      // GRBL's alarm lock after power-up or a reset has no ALARM:N; it still has a way out.
      view.alarm_text = "locked: the position is unknown after power-up or a reset";
      view.alarm_remedy = AlarmRemedy(11, snap.reset_required);
    }
    view.feed = snap.feed.value_or(0.0);
    view.spindle = snap.spindle.value_or(0.0);
    view.limit_pins = snap.pins;
    view.planner_free = snap.planner_free.value_or(-1);
    view.rx_free = snap.rx_free.value_or(-1);
    view.jogging = snap.jogging;
    view.status_count = snap.status_reports;
    view.position_trusted = snap.position_trusted;
    view.settling = snap.position_settling;
    view.reset_required = snap.reset_required;
    view.messages = snap.messages;
    for (size_t i = 0; i < view.axes.size() && i < snap.mpos.size(); ++i) {
      view.axes[i].position = snap.mpos[i];
      view.axes[i].work_position = i < snap.wpos.size() ? snap.wpos[i] : snap.mpos[i];
    }
    status_total += snap.status_reports;

    // Tell the operator once per change of link or alarm.
    const std::string link = LinkText(snap.link);
    if (reported_link_[view.name] != link) {
      reported_link_[view.name] = link;
      if (snap.link == robot::LinkState::kReady) {
        state_.Notify(Severity::kInfo, view.name + " connected: " + snap.firmware, false);
      } else if (snap.link == robot::LinkState::kLost || snap.link == robot::LinkState::kFailed ||
                 snap.link == robot::LinkState::kUnresponsive) {
        state_.Notify(Severity::kError, view.name + " link " + link + ": " + snap.link_message);
      }
    }
    if (reported_alarm_[view.name] != snap.alarm) {
      reported_alarm_[view.name] = snap.alarm;
      if (snap.alarm != 0) {
        state_.Notify(Severity::kError, view.name + " ALARM:" + std::to_string(snap.alarm) + " " + snap.alarm_text +
                                            ". " + view.alarm_remedy);
      }
    }
    if (view.role == "gantry") {
      have_gantry = true;
      for (const auto& axis : view.axes) gantry_position[axis.letter] = axis.position;
    }
    if (view.role == "arm" && state_.rig.profile && state_.rig.profile->arm) {
      const robot::ArmMount& mount = *state_.rig.profile->arm;
      for (size_t i = 0; i < 6 && i < view.axes.size(); ++i) {
        state_.rig.arm_joints_deg[i] = mount.axis_signs[i] * view.axes[i].position + mount.axis_offsets_deg[i];
      }
    }
  }
  // The 3D view and the simulated camera follow the machine: a new pose whenever new status
  // reports came in.
  if (state_.rig.profile && status_total != posed_status_total_) {
    posed_status_total_ = status_total;
    if (!have_gantry) gantry_position = HomePositions(*state_.rig.profile);
    services_.gantry_position->Set(gantry_position);
    services_.arm_joints->Set(JointsToBoard(state_.rig.arm_joints_deg));
    // The 3D view's actors are rebuilt only when something moved (reports come at 10 Hz).
    if (!posed_once_ || gantry_position != posed_gantry_ || state_.rig.arm_joints_deg != posed_arm_joints_) {
      posed_once_ = true;
      posed_gantry_ = gantry_position;
      posed_arm_joints_ = state_.rig.arm_joints_deg;
      UpdateRigPose(*state_.rig.profile, gantry_position, ArmPointsInCarriage(), state_.scene);
    }
  }
}

}  // namespace anthesis::gui
