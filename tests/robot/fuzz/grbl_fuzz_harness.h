// One fuzz input through everything that reads controller or user bytes: line assembly, message
// and status parsing, banner recognition, line cleaning, G-code parsing and interpretation, and
// stream accounting. Shared by the libFuzzer target (clang) and the replay unit test (any compiler).
#pragma once

#include <cstddef>
#include <cstdint>

namespace anthesis::robot::fuzz {

int GrblFuzzOneInput(const uint8_t* data, size_t size);

}  // namespace anthesis::robot::fuzz
