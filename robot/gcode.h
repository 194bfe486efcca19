// The G-code subset GRBL 1.1 executes, parsed and interpreted with GRBL's modal rules and
// error codes. Two users: the GRBL emulator (to execute lines and answer `error:N` exactly as
// GRBL would) and the client's safety check (to predict where every queued line will take the
// machine and refuse it before sending when a target leaves the soft limits).
//
// Positions are machine coordinates in axis units (mm, deg), indexed by GRBL axis order
// (X Y Z A B C ...). Arcs are cut into short lines within an arc tolerance, as GRBL does.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "calibration/base/expected.h"

namespace anthesis::robot::gcode {

inline constexpr int kMaxAxes = 9;
using AxisValues = std::array<double, kMaxAxes>;

// A line GRBL refuses, with its error:N code.
struct GcodeError {
  int grbl_code = 20;
  std::string message;
};

// One block (line), decoded but not yet executed.
struct Block {
  std::optional<long> line_number;     // N
  std::optional<int> motion;           // 0, 1, 2, 3, 382..385 (G38.2..5), 80
  std::optional<int> plane;            // 17, 18, 19
  std::optional<int> units;            // 20, 21
  std::optional<int> distance;         // 90, 91
  std::optional<int> arc_distance;     // 911 (G91.1; the only IJK mode GRBL supports)
  std::optional<int> feed_mode;        // 93, 94
  std::optional<int> wcs;              // 54..59
  std::optional<int> non_modal;        // 4, 10, 28, 30, 281, 301, 53, 92, 921
  std::optional<int> tool_length;      // 431 (G43.1), 49
  std::optional<int> program_flow;     // M0, M1, M2, M30
  std::optional<int> spindle;          // M3, M4, M5
  std::vector<int> coolant;            // M7, M8 (both allowed in one block), M9
  std::vector<int> aux;                // M62..M65 (grblHAL digital outputs)
  std::array<std::optional<double>, kMaxAxes> axes;  // axis words
  std::array<std::optional<double>, 3> ijk;
  std::optional<double> f, s, p, r, l, t;
  bool g53_with_motion() const { return non_modal && *non_modal == 53; }
};

struct ParseOptions {
  int axis_count = 3;          // axis words beyond this are errors (GRBL: error:20)
  bool allow_aux_outputs = false;  // M62-M65 (grblHAL, FluidNC)
};

// Parses a prepared line (upper case, no spaces or comments; see grbl::PrepareLine).
// Not for `$` lines. Error codes as GRBL: 1, 2, 20, 21, 23, 25.
std::variant<Block, GcodeError> ParseBlock(std::string_view line, const ParseOptions& options);

// Axis configuration the interpreter needs: which axes are rotary (not scaled by G20) and the
// rates used for G0.
struct AxisSetup {
  int axis_count = 3;
  std::array<bool, kMaxAxes> rotary{};
  AxisValues max_rate{};  // units/min
  AxisValues travel_min{};  // soft limits, machine coordinates
  AxisValues travel_max{};
  bool soft_limits = false;
  double arc_tolerance_mm = 0.002;  // GRBL $12
  ParseOptions parse;
};

// One straight move in machine coordinates.
struct Segment {
  AxisValues target{};
  double feed = 0.0;      // units/min; for a rapid, the rapid rate along the move
  bool rapid = false;
  long line_number = 0;   // N of the block (0 if none)
};

// What executing a block asks of the machine, in order: motions, then dwell, then outputs.
struct Execution {
  std::vector<Segment> segments;
  double dwell_s = -1.0;          // G4 P (>= 0 when present)
  bool synchronise = false;       // GRBL waits for the planner to empty first (G4, M-codes...)
  bool homing_position_changes = false;
  std::optional<int> spindle;     // new spindle state after the block: 3, 4, 5
  std::optional<double> spindle_speed;
  bool mist = false, flood = false;  // coolant state after the block
  bool coolant_changed = false;
  std::vector<std::pair<int, bool>> aux_changes;  // (output, on)
  std::optional<int> program_flow;  // 0, 1, 2, 30
  bool probe = false;
};

// GRBL's parser state: modal groups, offsets, position at the end of everything interpreted.
class Interpreter {
 public:
  explicit Interpreter(AxisSetup setup);

  const AxisSetup& setup() const { return setup_; }
  // New limits or rates (after a `$` setting change); the modal state and position are kept.
  void set_setup(const AxisSetup& setup) { setup_ = setup; }
  // Machine position after the last interpreted block.
  const AxisValues& position() const { return position_; }
  void SetPosition(const AxisValues& machine_position) { position_ = machine_position; }
  // Work coordinate offset in effect (WCS + G92), machine = work + offset.
  AxisValues WorkOffset() const;
  void SetCoordinateSystem(int index /*0..5 = G54..G59*/, const AxisValues& offset);
  void SetG92Offset(const AxisValues& offset) { g92_ = offset; }
  void SetStoredPosition(int which /*28 or 30*/, const AxisValues& machine_position);
  // Takes a reported WCO (work = machine - WCO) as the offset of the active system (G92 cleared).
  void SetWorkOffset(const AxisValues& wco);

  // Back to power-up modal state (G0 G54 G17 G21 G90 G94 M5 M9 F0 S0), as after a soft reset.
  void ResetModal();

  // Interprets one block: updates the modal state and position on success, leaves everything
  // unchanged on error (with GRBL's code). Soft limits (when enabled in the setup) fail with
  // code -2 ("ALARM:2"-class: GRBL raises an alarm rather than an error for G-code motion).
  std::variant<Execution, GcodeError> Execute(const Block& block);
  // A `$J=` jog (the text after '='): does not change the modal state. Soft limits: error:15.
  std::variant<Execution, GcodeError> ExecuteJog(std::string_view jog_words);

  // The modal state as `$G` prints it: "G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0".
  std::string ParserStateText() const;
  // Preamble that restores the modal state on a fresh controller (for resuming a program).
  std::string ModalPreamble() const;

  bool absolute() const { return absolute_; }
  double feed() const { return feed_; }
  int spindle_state() const { return spindle_; }
  bool mist() const { return mist_; }
  bool flood() const { return flood_; }

 private:
  double ToMachineUnits(int axis, double value) const;
  std::optional<GcodeError> CheckLimits(const std::vector<Segment>& segments, int code) const;
  std::variant<Execution, GcodeError> ArcSegments(const Block& block, const AxisValues& target,
                                                  bool clockwise, Execution& ex) const;

  AxisSetup setup_;
  AxisValues position_{};
  std::array<AxisValues, 6> wcs_offsets_{};
  AxisValues g92_{};
  AxisValues g28_{};
  AxisValues g30_{};
  int motion_ = 0;
  int plane_ = 17;
  bool inches_ = false;
  bool absolute_ = true;
  bool inverse_time_ = false;
  int wcs_ = 0;
  double feed_ = 0.0;
  double spindle_speed_ = 0.0;
  int spindle_ = 5;
  bool mist_ = false;
  bool flood_ = false;
  double tool_length_offset_ = 0.0;
};

}  // namespace anthesis::robot::gcode
