// Where tests find the real data (the CMake option ANTHESIS_DATA_DIR, ../shared/data by default,
// or the environment variable of that name) and the built `anthesis` binary. Tests that need the data call ANTHESIS_REQUIRE_DATA and skip
// cleanly when it is absent.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>

namespace anthesis::testing {

// The data folder's sub-folder (e.g. "middlebury"), when it exists.
std::optional<std::filesystem::path> DataDir(const std::string& subfolder);

// Path of the `anthesis` binary under test ($ANTHESIS_BINARY overrides the built one).
std::filesystem::path AnthesisBinary();

// The repository's root ($ANTHESIS_SOURCE_DIR overrides), for resources/ and scripts.
std::filesystem::path SourceDir();

// A fresh, empty temporary folder for one test (removed by the caller or left for inspection).
std::filesystem::path MakeTempDir(const std::string& name);

// Runs a shell command; returns its exit code and captures stdout (and stderr, merged, if asked).
struct CommandResult {
  int exit_code = -1;
  std::string output;
};
CommandResult RunCommand(const std::string& command, bool merge_stderr = false);

}  // namespace anthesis::testing

#define ANTHESIS_REQUIRE_DATA(var, subfolder)                                      \
  const auto var##_opt = ::anthesis::testing::DataDir(subfolder);                  \
  if (!var##_opt) GTEST_SKIP() << "data folder '" << subfolder << "' not present"; \
  const std::filesystem::path var = *var##_opt
