#include "gui/app/rig_state.h"

namespace anthesis::gui {

ControllerView* RigState::Find(const std::string& name) {
  for (auto& c : controllers) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

const ControllerView* RigState::Find(const std::string& name) const {
  for (const auto& c : controllers) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

RigState MakeRigState(std::shared_ptr<const robot::RigProfile> profile) {
  RigState rig;
  rig.profile = profile;
  if (!profile) return rig;
  rig.name = profile->name;
  rig.description = profile->description;
  rig.source = profile->source.string();
  rig.simulated = true;
  for (const auto& c : profile->controllers) {
    ControllerView view;
    view.name = c.name;
    view.role = robot::ControllerRoleName(c.role);
    view.port = c.port;
    view.simulated = c.IsSimulated();
    rig.simulated = rig.simulated && view.simulated;
    for (const auto& a : c.axes) {
      AxisView axis;
      axis.letter = a.letter;
      axis.units = robot::AxisUnitsName(a.units);
      axis.min = a.min;
      axis.max = a.max;
      view.axes.push_back(axis);
    }
    rig.controllers.push_back(std::move(view));
  }
  if (profile->arm) {
    for (int i = 0; i < 6; ++i) rig.arm_joints_deg[i] = profile->arm->arm.ready_joints_deg[i];
  }
  return rig;
}

nlohmann::json RigState::ToJson() const {
  nlohmann::json j;
  j["loaded"] = profile != nullptr;
  j["name"] = name;
  j["description"] = description;
  j["source"] = source;
  j["simulated"] = simulated;
  j["stopped"] = stopped;
  j["arm_joints_deg"] = arm_joints_deg;
  j["ports"] = ports;
  for (const auto& c : controllers) {
    nlohmann::json axes = nlohmann::json::object();
    for (const auto& a : c.axes) {
      axes[std::string(1, a.letter)] = {{"units", a.units},
                                        {"min", a.min},
                                        {"max", a.max},
                                        {"position", a.position},
                                        {"work_position", a.work_position}};
    }
    j[c.name] = {{"role", c.role},
                 {"port", c.port},
                 {"simulated", c.simulated},
                 {"connected", c.connected},
                 {"connecting", c.connecting},
                 {"state", c.state},
                 {"version", c.version},
                 {"homed", c.homed},
                 {"position_trusted", c.position_trusted},
                 {"settling", c.settling},
                 {"reset_required", c.reset_required},
                 {"messages", c.messages},
                 {"alarm_code", c.alarm_code},
                 {"alarm_text", c.alarm_text},
                 {"alarm_remedy", c.alarm_remedy},
                 {"last_error", c.last_error},
                 {"feed", c.feed},
                 {"limit_pins", c.limit_pins},
                 {"planner_free", c.planner_free},
                 {"rx_free", c.rx_free},
                 {"jogging", c.jogging},
                 {"status_count", c.status_count},
                 {"axes", axes}};
  }
  return j;
}

}  // namespace anthesis::gui
