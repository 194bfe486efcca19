// libFuzzer entry point for the GRBL message/status parser and the G-code interpreter.
//   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DANTHESIS_FUZZ=ON ...
//   build-fuzz/bin/grbl_parser_fuzz -max_total_time=60 build-fuzz/fuzz-corpus tests/robot/fuzz/corpus
#include <cstddef>
#include <cstdint>

#include "tests/robot/fuzz/grbl_fuzz_harness.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return anthesis::robot::fuzz::GrblFuzzOneInput(data, size);
}
