#include "tests/support/test_data.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>

namespace anthesis::testing {

namespace fs = std::filesystem;

namespace {
std::string EnvOr(const char* name, const char* fallback) {
  const char* env = std::getenv(name);
  return (env != nullptr && *env != '\0') ? std::string(env) : std::string(fallback);
}
}  // namespace

std::optional<fs::path> DataDir(const std::string& subfolder) {
  const std::string root = EnvOr("ANTHESIS_DATA_DIR", ANTHESIS_DEFAULT_DATA_DIR);
  if (root.empty()) return std::nullopt;
  const fs::path dir = fs::path(root) / subfolder;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return std::nullopt;
  return dir;
}

fs::path AnthesisBinary() { return EnvOr("ANTHESIS_BINARY", ANTHESIS_DEFAULT_BINARY); }

fs::path SourceDir() { return EnvOr("ANTHESIS_SOURCE_DIR", ANTHESIS_DEFAULT_SOURCE_DIR); }

fs::path MakeTempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("anthesis-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

CommandResult RunCommand(const std::string& command, bool merge_stderr) {
  CommandResult result;
  const std::string full = merge_stderr ? command + " 2>&1" : command;
  FILE* pipe = ::popen(full.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

}  // namespace anthesis::testing
