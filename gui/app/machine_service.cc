#include "gui/app/machine_service.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>

namespace anthesis::gui {

namespace fs = std::filesystem;

MachineService::~MachineService() { Reset(); }

void MachineService::Reset() {
  for (auto& [name, client] : clients_) client->Close();
  clients_.clear();
  pending_.clear();
  for (auto& [name, emulator] : emulators_) emulator->Stop();
  emulators_.clear();
  if (!sim_dir_.empty()) {
    std::error_code ec;
    fs::remove_all(sim_dir_, ec);
    sim_dir_.clear();
  }
}

Status MachineService::StartSimulation(const robot::RigProfile& profile, double time_scale) {
  Reset();
  // The ptys get stable names in a per-session folder, shown in the port list.
  sim_dir_ = fs::temp_directory_path() / ("anthesis-sim-" + std::to_string(::getpid()));
  std::error_code ec;
  fs::create_directories(sim_dir_, ec);
  for (const auto& controller : profile.controllers) {
    if (!controller.IsSimulated()) continue;
    robot::sim::EmulatorOptions options;
    options.machine = robot::sim::MachineOptions::FromProfile(controller);
    options.time_scale = time_scale;
    options.pty_link = (sim_dir_ / controller.name).string();
    auto emulator = std::make_unique<robot::sim::GrblEmulator>(options);
    const Status started = emulator->Start();
    if (!started.ok()) {
      return MakeError(started.error().code,
                       "cannot start the " + controller.name + " emulator: " + started.error().message);
    }
    emulators_[controller.name] = std::move(emulator);
  }
  return Status::Ok();
}

std::string MachineService::EmulatorPort(const std::string& controller) const {
  const auto it = emulators_.find(controller);
  return it == emulators_.end() ? "" : it->second->port();
}

robot::sim::GrblEmulator* MachineService::Emulator(const std::string& controller) {
  const auto it = emulators_.find(controller);
  return it == emulators_.end() ? nullptr : it->second.get();
}

std::vector<std::string> MachineService::ListPorts() const {
  std::vector<std::string> ports;
  for (const auto& [name, emulator] : emulators_) ports.push_back(emulator->port());
  std::error_code ec;
  if (fs::is_directory("/dev/serial/by-id", ec)) {
    for (const auto& entry : fs::directory_iterator("/dev/serial/by-id", ec)) ports.push_back(entry.path().string());
  }
  std::vector<std::string> devices;
  for (const auto& entry : fs::directory_iterator("/dev", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("ttyUSB", 0) == 0 || name.rfind("ttyACM", 0) == 0) devices.push_back(entry.path().string());
  }
  std::sort(devices.begin(), devices.end());
  ports.insert(ports.end(), devices.begin(), devices.end());
  return ports;
}

Status MachineService::Connect(const robot::ControllerProfile& controller, const std::string& port) {
  Disconnect(controller.name);
  auto options = robot::GrblClientOptions::FromProfile(controller, port);
  auto client = robot::GrblClient::Open(options);
  if (!client.ok()) return client.error();
  clients_[controller.name] = std::move(client).value();
  return Status::Ok();
}

void MachineService::Disconnect(const std::string& controller) {
  const auto it = clients_.find(controller);
  if (it == clients_.end()) return;
  it->second->Close();
  clients_.erase(it);
  std::erase_if(pending_, [&](const Tracked& t) { return t.controller == controller; });
}

robot::GrblClient* MachineService::Client(const std::string& controller) {
  const auto it = clients_.find(controller);
  return it == clients_.end() ? nullptr : it->second.get();
}

std::vector<std::string> MachineService::ConnectedControllers() const {
  std::vector<std::string> names;
  for (const auto& [name, client] : clients_) names.push_back(name);
  return names;
}

void MachineService::Track(const std::string& controller, const std::string& what, robot::CommandFuture future) {
  pending_.push_back({controller, what, std::move(future)});
}

std::vector<CommandOutcome> MachineService::Poll() {
  std::vector<CommandOutcome> done;
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->future.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
      ++it;
      continue;
    }
    const robot::CommandResult& result = it->future.get();
    done.push_back({it->controller, it->what, result.ok, result.ok ? "" : result.Describe()});
    it = pending_.erase(it);
  }
  return done;
}

std::string AlarmRemedy(int code, bool reset_required) {
  std::string way;
  switch (code) {
    case 1:
      way = "Press Reset, then Unlock and jog off the limit switch; re-home before running.";
      break;
    case 2:
      way = "Press Reset, then Unlock; the position is kept, but check the target that left the travel.";
      break;
    case 3:
      way = "Press Unlock (or Reset) and re-home: the position was lost when motion was interrupted.";
      break;
    case 4:
    case 5:
      way = "Check the probe and its wiring, press Reset, then Unlock.";
      break;
    case 6:
    case 7:
      way = "Homing was interrupted: press Reset, then Home again.";
      break;
    case 8:
      way = "The pull-off did not clear the switch: check the switch and $27, press Reset, then Home.";
      break;
    case 9:
      way = "No limit switch found: check the switch wiring and homing direction, press Reset, then Home.";
      break;
    case 10:
      way = "Release the e-stop, then press Reset and Home.";
      break;
    case 11:
      way = "Press Home (or Unlock if you know the position is right).";
      break;
    default:
      way = "Press Reset, then Unlock or Home.";
      break;
  }
  if (reset_required && way.rfind("Press Reset", 0) != 0) way = "Press Reset first. " + way;
  return way;
}

}  // namespace anthesis::gui
