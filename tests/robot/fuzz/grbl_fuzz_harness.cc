#include "tests/robot/fuzz/grbl_fuzz_harness.h"

#include <string>
#include <string_view>
#include <vector>

#include "robot/gcode.h"
#include "robot/grbl_protocol.h"
#include "robot/grbl_stream.h"

namespace anthesis::robot::fuzz {

namespace {

// Makes the compiler keep a value without printing it.
template <typename T>
void Keep(const T& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

}  // namespace

int GrblFuzzOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  // As the controller's bytes: split into lines, parse each as a message.
  grbl::LineAssembler assembler(256);
  std::vector<std::string> lines;
  // Feed in two pieces to exercise partial lines.
  assembler.Feed(input.substr(0, size / 2), lines);
  assembler.Feed(input.substr(size / 2), lines);
  grbl::StreamAccounting stream(128);
  for (int i = 0; i < 4; ++i) {
    grbl::StreamLine l;
    l.text = "G1X" + std::to_string(i);
    (void)stream.Enqueue(l);
  }
  while (stream.TakeSendable()) {
  }
  for (const std::string& line : lines) {
    const grbl::Message m = grbl::ParseLine(line);
    Keep(m);
    Keep(grbl::ParseStatusReport(line));
    Keep(grbl::ParseBanner(line));
    if (m.kind == grbl::MessageKind::kOk || m.kind == grbl::MessageKind::kError) {
      Keep(stream.OnAnswer(m.kind == grbl::MessageKind::kOk, m.code));
    }
  }
  // As user G-code: clean, parse and interpret line by line with soft limits on.
  gcode::AxisSetup setup;
  setup.axis_count = 3;
  setup.soft_limits = true;
  for (int a = 0; a < 3; ++a) {
    setup.travel_min[a] = -500.0;
    setup.travel_max[a] = 0.0;
    setup.max_rate[a] = 3000.0;
  }
  gcode::Interpreter interpreter(setup);
  size_t start = 0;
  while (start <= input.size()) {
    size_t end = input.find('\n', start);
    if (end == std::string_view::npos) end = input.size();
    const std::string_view raw = input.substr(start, end - start);
    auto prepared = grbl::PrepareLine(raw, 256);
    if (prepared.ok() && !prepared->text.empty()) {
      if (prepared->text.rfind("$J=", 0) == 0) {
        Keep(interpreter.ExecuteJog(prepared->text.substr(3)));
      } else {
        auto block = gcode::ParseBlock(prepared->text, setup.parse);
        if (std::holds_alternative<gcode::Block>(block)) Keep(interpreter.Execute(std::get<gcode::Block>(block)));
      }
      Keep(grbl::IsSynchronising(prepared->text));
      Keep(grbl::NeedsExclusiveSend(prepared->text));
    }
    start = end + 1;
  }
  return 0;
}

}  // namespace anthesis::robot::fuzz
