// `anthesis gantry --port P [--baud B] [--rig PROFILE] status|home|unlock|jog X10|move X.. Y.. Z..|
// reset|settings`: the GRBL gantry from the command line, through the same client the station uses.
#include <cmath>
#include <iostream>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/rig_cli.h"

namespace anthesis::cli {

void RegisterGantryCommand(CLI::App& app) {
  auto o = std::make_shared<MachineCommandOptions>();
  auto* cmd = app.add_subcommand("gantry", "Drive a GRBL gantry: status, home, unlock, jog, move, reset, settings");
  AddMachineOptions(cmd, *o,
                    "status | home | unlock | jog X10 [Y-5 ...] (relative, clamped to the soft limits) | "
                    "move X.. [Y.. Z..] (machine coordinates, mm) | reset | settings [--set ID=VALUE]");
  cmd->callback([o] {
    const std::string name = "gantry";
    const std::string& action = o->action;
    static const std::vector<std::string> known = {"status", "home", "unlock", "jog", "move", "reset", "settings"};
    if (std::find(known.begin(), known.end(), action) == known.end()) {
      Fail(name, MakeError(ErrorCode::kInvalidArgument,
                           "unknown action '" + action + "' (status, home, unlock, jog, move, reset, settings)"));
    }
    MachineConnection c = ConnectMachine(name, *o, robot::ControllerRole::kGantry);
    robot::GrblClient& client = *c.client;
    if (action == "status") {
      const robot::MachineSnapshot s = client.Snapshot();
      if (o->json) {
        std::cout << SnapshotJson(s, c.controller).dump(2) << '\n';
      } else {
        PrintSnapshot(s, c.controller);
      }
      return;
    }
    if (RunCommonAction(name, *o, c)) return;
    const std::map<char, double> words = ParseAxisWords(name, o->words, c.controller);
    PrepareForMotion(name, *o, c);
    const std::vector<double> from = client.Snapshot().mpos;
    double distance = 0.0;
    for (const auto& [letter, v] : words) {
      const int i = robot::GrblAxisIndex(letter);
      const double start = i < static_cast<int>(from.size()) ? from[i] : 0.0;
      distance += action == "jog" ? v * v : (v - start) * (v - start);
    }
    distance = std::sqrt(distance);
    robot::CommandFuture sent = action == "jog" ? client.JogStep(words, o->feed) : client.MoveTo(words, o->feed);
    AwaitOrFail(name, sent, 5000);
    WaitIdleOrFail(name, client, MoveTimeoutMs(*o, c.controller, distance,
                                                action == "jog" && o->feed <= 0 ? c.controller.jog.max_rate : o->feed));
    if (o->json) {
      std::cout << SnapshotJson(client.Snapshot(), c.controller).dump(2) << '\n';
    } else {
      PrintSnapshot(client.Snapshot(), c.controller);
    }
  });
}

}  // namespace anthesis::cli
