#include <gtest/gtest.h>

#include "tests/support/test_data.h"

namespace anthesis::testing {
namespace {

TEST(CliVersion, PrintsLibraryVersionsAsJson) {
  const auto result = RunCommand(AnthesisBinary().string() + " version --json");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.output.find("\"opencv\": \"4."), std::string::npos) << result.output;
}

TEST(CliVersion, UnknownSubcommandIsABadInputExit) {
  const auto result = RunCommand(AnthesisBinary().string() + " no-such-command", true);
  EXPECT_EQ(result.exit_code, 2) << result.output;
}

}  // namespace
}  // namespace anthesis::testing
