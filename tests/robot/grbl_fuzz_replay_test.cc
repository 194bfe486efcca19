// The fuzz harness (tests/robot/fuzz/) under any compiler: the seed corpus and thousands of
// mutations of it go through every parser; this run is also the sanitizer build's fuzz check.
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "robot/grbl_protocol.h"
#include "tests/robot/fuzz/grbl_fuzz_harness.h"
#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

std::vector<std::string> Corpus() {
  std::vector<std::string> seeds;
  for (const auto& entry : std::filesystem::directory_iterator(testing::SourceDir() / "tests" / "robot" / "fuzz" / "corpus")) {
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    seeds.push_back(ss.str());
  }
  return seeds;
}

TEST(GrblFuzzReplay, SeedCorpusAndMutationsParseWithoutCrashing) {
  const std::vector<std::string> seeds = Corpus();
  ASSERT_GE(seeds.size(), 5u);
  std::mt19937 rng(2024);
  int runs = 0;
  for (const auto& s : seeds) {
    EXPECT_EQ(fuzz::GrblFuzzOneInput(reinterpret_cast<const uint8_t*>(s.data()), s.size()), 0);
    ++runs;
  }
  for (int k = 0; k < 20000; ++k) {
    std::string input = seeds[rng() % seeds.size()];
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits && !input.empty(); ++e) {
      const size_t at = rng() % input.size();
      switch (rng() % 4) {
        case 0: input[at] = static_cast<char>(rng() & 0xFF); break;                          // flip a byte
        case 1: input.insert(at, 1, "<>|:,.-0123456789\r\n$[]GMXYZF"[rng() % 29]); break;   // grammar byte
        case 2: input.erase(at, 1 + rng() % 4); break;                                        // drop bytes
        default: input.insert(at, seeds[rng() % seeds.size()].substr(0, rng() % 40)); break;  // splice
      }
    }
    EXPECT_EQ(fuzz::GrblFuzzOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size()), 0);
    ++runs;
  }
  EXPECT_EQ(runs, static_cast<int>(seeds.size()) + 20000);
  // The parser still gets the seeds right after all that.
  EXPECT_EQ(grbl::ParseLine("<Idle|MPos:0.000,0.000,0.000|FS:0,0>").kind, grbl::MessageKind::kStatus);
}

}  // namespace
}  // namespace anthesis::robot
