#include "robot/end_effector.h"

#include <cmath>

#include "robot/gcode.h"
#include "robot/grbl_protocol.h"
#include "robot/internal/placeholders.h"

namespace anthesis::robot {

void AccessoryState::Apply(const std::string& prepared_line) {
  gcode::ParseOptions options;
  options.axis_count = 9;
  options.allow_aux_outputs = true;
  auto parsed = gcode::ParseBlock(prepared_line, options);
  if (!std::holds_alternative<gcode::Block>(parsed)) return;
  const gcode::Block& b = std::get<gcode::Block>(parsed);
  if (b.s) spindle_speed = *b.s;
  if (b.spindle) spindle = *b.spindle;
  for (int c : b.coolant) {
    if (c == 7) mist = true;
    if (c == 8) flood = true;
    if (c == 9) mist = flood = false;
  }
  for (int m : b.aux) {
    if (!b.p || *b.p > 31) continue;
    const auto bit = 1u << (static_cast<int>(*b.p) & 31);
    aux = (m == 62 || m == 64) ? (aux | bit) : (aux & ~bit);
  }
}

namespace {

// An action line may only switch outputs and wait: no motion, no modal changes, no program end.
Status CheckActionLine(const std::string& prepared, const std::string& action) {
  gcode::ParseOptions options;
  options.axis_count = 9;
  options.allow_aux_outputs = true;
  auto parsed = gcode::ParseBlock(prepared, options);
  if (std::holds_alternative<gcode::GcodeError>(parsed)) {
    return MakeError(ErrorCode::kInvalidArgument, "action '" + action + "': line '" + prepared +
                                                      "': " + std::get<gcode::GcodeError>(parsed).message);
  }
  const gcode::Block& b = std::get<gcode::Block>(parsed);
  bool axes = false;
  for (const auto& a : b.axes) axes = axes || a.has_value();
  const bool dwell = b.non_modal && *b.non_modal == 4;
  if (axes || b.motion || b.program_flow || b.plane || b.units || b.distance || b.wcs || b.f ||
      (b.non_modal && !dwell) || b.r || b.l || b.ijk[0] || b.ijk[1] || b.ijk[2]) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "action '" + action + "': line '" + prepared +
                         "' does more than switch outputs or dwell (only M3/M4/M5 S, M7/M8/M9, M62-M65 P, G4 P)");
  }
  if (dwell && (!b.p || *b.p < 0)) {
    return MakeError(ErrorCode::kInvalidArgument, "action '" + action + "': G4 needs P seconds");
  }
  return Status::Ok();
}

}  // namespace

Expected<std::string> EndEffector::Expand(const std::string& line, const Parameters& parameters) const {
  std::string out;
  size_t last = 0;
  for (const internal::Placeholder& p : internal::FindPlaceholders(line)) {
    const auto value = parameters.find(p.name);
    if (value == parameters.end()) return MakeError(ErrorCode::kInvalidArgument, "unknown parameter {" + p.name + "}");
    if (!(value->second >= 0.0) || !std::isfinite(value->second)) {
      return MakeError(ErrorCode::kInvalidArgument, "parameter " + p.name + " must be a finite value >= 0");
    }
    out.append(line, last, p.position - last);
    out += grbl::FormatNumber(value->second, 3);
    last = p.position + p.length;
  }
  out.append(line, last, std::string::npos);
  auto prepared = grbl::PrepareLine(out, 79);
  if (!prepared.ok()) return MakeError(ErrorCode::kInvalidArgument, "line '" + out + "': " + prepared.error().message);
  return prepared->text;
}

Expected<EndEffector> EndEffector::Create(const EndEffectorProfile& profile) {
  EndEffector e(profile);
  if (profile.actions.empty()) return MakeError(ErrorCode::kInvalidArgument, "end-effector has no actions");
  for (const auto& [name, lines] : profile.actions) {
    for (const auto& line : lines) {
      auto expanded = e.Expand(line, profile.parameters);
      if (!expanded.ok()) return MakeError(ErrorCode::kInvalidArgument, "action '" + name + "': " + expanded.error().message);
      ANTHESIS_RETURN_IF_ERROR(CheckActionLine(*expanded, name));
    }
  }
  for (const auto& [name, steps] : profile.sequences) {
    for (const auto& step : steps) {
      if (profile.actions.count(step) == 0) {
        return MakeError(ErrorCode::kInvalidArgument, "sequence '" + name + "' uses unknown action '" + step + "'");
      }
    }
  }
  return e;
}

std::vector<std::string> EndEffector::ActionNames() const {
  std::vector<std::string> names;
  for (const auto& [name, lines] : profile_.actions) names.push_back(name);
  return names;
}

std::vector<std::string> EndEffector::SequenceNames() const {
  std::vector<std::string> names;
  for (const auto& [name, steps] : profile_.sequences) names.push_back(name);
  return names;
}

Expected<std::vector<std::string>> EndEffector::ActionLines(const std::string& action,
                                                            const Parameters& overrides) const {
  const auto it = profile_.actions.find(action);
  if (it == profile_.actions.end()) {
    std::string known;
    for (const auto& n : ActionNames()) known += (known.empty() ? "" : ", ") + n;
    return MakeError(ErrorCode::kNotFound, "no end-effector action '" + action + "' (known: " + known + ")");
  }
  Parameters parameters = profile_.parameters;
  for (const auto& [name, value] : overrides) {
    if (parameters.count(name) == 0) return MakeError(ErrorCode::kInvalidArgument, "unknown parameter '" + name + "'");
    parameters[name] = value;
  }
  std::vector<std::string> lines;
  for (const auto& line : it->second) {
    auto expanded = Expand(line, parameters);
    if (!expanded.ok()) return expanded.error();
    ANTHESIS_RETURN_IF_ERROR(CheckActionLine(*expanded, action));
    lines.push_back(*expanded);
  }
  return lines;
}

Expected<std::vector<std::string>> EndEffector::SequenceLines(const std::string& sequence,
                                                              const Parameters& overrides) const {
  const auto it = profile_.sequences.find(sequence);
  if (it == profile_.sequences.end()) return MakeError(ErrorCode::kNotFound, "no end-effector sequence '" + sequence + "'");
  std::vector<std::string> lines;
  for (const auto& action : it->second) {
    auto part = ActionLines(action, overrides);
    if (!part.ok()) return part.error();
    lines.insert(lines.end(), part->begin(), part->end());
  }
  return lines;
}

double EndEffector::DwellSeconds(const std::vector<std::string>& lines) {
  double total = 0.0;
  for (const auto& line : lines) {
    const size_t g4 = line.find("G4P");
    if (g4 != std::string::npos) total += std::strtod(line.c_str() + g4 + 3, nullptr);
  }
  return total;
}

AccessoryState EndEffector::After(const std::vector<std::string>& lines, AccessoryState start) {
  for (const auto& line : lines) start.Apply(line);
  return start;
}

}  // namespace anthesis::robot
