// `anthesis version [--json]`: the program version and the library versions it was built with.
#include <iostream>

#include <Eigen/Core>
#include <ceres/version.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/version.hpp>

#include "gui/cli/commands.h"

#ifndef ANTHESIS_VERSION
#define ANTHESIS_VERSION "unknown"
#endif

namespace anthesis::cli {

void RegisterVersionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("version", "Print the version and the libraries built with");
  auto json_out = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json_out, "Print as JSON");
  cmd->callback([json_out] {
    nlohmann::json j = {
        {"anthesis", ANTHESIS_VERSION},
        {"opencv", CV_VERSION},
        {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
                      "." + std::to_string(EIGEN_MINOR_VERSION)},
        {"ceres", CERES_VERSION_STRING},
    };
    if (*json_out) {
      std::cout << j.dump(2) << '\n';
    } else {
      for (auto& [key, value] : j.items()) std::cout << key << ' ' << value.get<std::string>() << '\n';
    }
  });
}

}  // namespace anthesis::cli
