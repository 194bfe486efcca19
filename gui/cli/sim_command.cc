// `anthesis sim gantry|arm --pty-link PATH [--time-scale K] [--rig PROFILE] [--control SOCKET]
// [--events-log FILE] [--reset-on-open]`: a simulated GRBL controller on a pseudo-terminal. Prints
// the pty path and runs until SIGTERM or SIGINT, then removes its link and socket and exits 0.
// Faults on demand through the control socket (one command per line: unplug [ms], garbage,
// drop-ok [n], stall [ms], limit X+|X-, release, alarm N, state, outputs, executed), e.g.
//   echo "limit X+" | socat - UNIX-CONNECT:/tmp/gantry.ctl
#include <signal.h>

#include <iostream>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "robot/rig_profile.h"
#include "robot/sim/grbl_emulator.h"

namespace anthesis::cli {

namespace {

struct SimOptions {
  std::string kind;
  std::string pty_link;
  double time_scale = 1.0;
  std::string rig;
  std::string controller;
  std::string control;
  std::string events_log;
  bool reset_on_open = false;
};

}  // namespace

void RegisterSimCommand(CLI::App& app) {
  auto o = std::make_shared<SimOptions>();
  auto* cmd = app.add_subcommand("sim", "Run a simulated GRBL controller (gantry or arm) on a pseudo-terminal");
  cmd->add_option("kind", o->kind, "gantry (3 linear axes, GRBL 1.1) or arm (6 rotary axes, grblHAL)")->required();
  cmd->add_option("--pty-link", o->pty_link, "Symlink to create for the pty (what clients open)")->required();
  cmd->add_option("--time-scale", o->time_scale, "Simulated seconds per real second (faster tests), default 1");
  cmd->add_option("--rig", o->rig, "Rig profile for axes, limits and rates (default: harvester / pollinator)");
  cmd->add_option("--controller", o->controller, "Controller name in the profile (default: by kind)");
  cmd->add_option("--control", o->control, "Unix socket for fault injection and queries");
  cmd->add_option("--events-log", o->events_log, "JSON-lines file of end-effector outputs and executed lines");
  cmd->add_flag("--reset-on-open", o->reset_on_open, "Reset when the port opens, like an Arduino (loses homing)");
  cmd->callback([o] {
    const std::string name = "sim";
    if (o->kind != "gantry" && o->kind != "arm") {
      Fail(name, MakeError(ErrorCode::kInvalidArgument, "kind must be gantry or arm, not '" + o->kind + "'"));
    }
    if (!(o->time_scale > 0.0 && o->time_scale <= 1000.0)) {
      Fail(name, MakeError(ErrorCode::kInvalidArgument, "--time-scale must be in (0, 1000]"));
    }
    const robot::ControllerRole role = o->kind == "arm" ? robot::ControllerRole::kArm : robot::ControllerRole::kGantry;
    const std::string rig_name = !o->rig.empty() ? o->rig : (o->kind == "arm" ? "pollinator" : "harvester");
    const robot::RigProfile rig = OrFail(name, robot::LoadRigProfile(robot::RigProfilePath(rig_name)));
    const robot::ControllerProfile* controller = nullptr;
    for (const auto& c : rig.controllers) {
      if (!o->controller.empty() ? c.name == o->controller : c.role == role) controller = &c;
    }
    if (controller == nullptr) {
      Fail(name, MakeError(ErrorCode::kInvalidArgument, "rig '" + rig.name + "' has no " + o->kind + " controller"));
    }
    robot::sim::EmulatorOptions options;
    options.machine = robot::sim::MachineOptions::FromProfile(*controller);
    options.time_scale = o->time_scale;
    options.pty_link = o->pty_link;
    options.control_socket = o->control;
    options.events_log = o->events_log;
    options.reset_on_open = o->reset_on_open;
    // Block the stop signals before any thread starts, so they all inherit the mask and the
    // main thread alone receives them through sigwait.
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop, nullptr);
    robot::sim::GrblEmulator emulator(options);
    const Status started = emulator.Start();
    if (!started.ok()) Fail(name, started.error());
    const robot::sim::EmulatorSnapshot s = emulator.Snapshot();
    std::cout << "pty " << emulator.port() << '\n'
              << "controller " << controller->name << " of rig " << rig.name << " ("
              << robot::GrblFlavourName(controller->flavour) << ", " << s.axis_count << " axes, time scale "
              << o->time_scale << ")" << std::endl;
    if (!o->control.empty()) std::cout << "control " << o->control << std::endl;
    int signal = 0;
    sigwait(&stop, &signal);
    emulator.Stop();
    std::cout << "stopped (" << (signal == SIGINT ? "SIGINT" : "SIGTERM") << ")" << std::endl;
  });
}

}  // namespace anthesis::cli
