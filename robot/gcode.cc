#include "robot/gcode.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>


namespace anthesis::robot::gcode {

namespace {

constexpr double kMmPerInch = 25.4;
constexpr const char* kAxisLetters = "XYZABC";  // GRBL order; U V W are not axes here

int AxisIndex(char letter) {
  for (int i = 0; kAxisLetters[i] != '\0'; ++i) {
    if (kAxisLetters[i] == letter) return i;
  }
  return -1;
}

GcodeError Err(int code, std::string message) { return GcodeError{code, std::move(message)}; }

bool ReadNumber(std::string_view line, size_t& i, double* value) {
  // GRBL's read_float: optional sign, digits with at most one '.', no exponent.
  const size_t start = i;
  if (i < line.size() && (line[i] == '-' || line[i] == '+')) ++i;
  bool digits = false;
  bool dot = false;
  while (i < line.size()) {
    const char c = line[i];
    if (c >= '0' && c <= '9') {
      digits = true;
    } else if (c == '.' && !dot) {
      dot = true;
    } else {
      break;
    }
    ++i;
  }
  if (!digits || i - start > 30) return false;
  char buffer[40];
  const size_t n = i - start;
  std::memcpy(buffer, line.data() + start, n);
  buffer[n] = '\0';
  *value = std::strtod(buffer, nullptr);
  return std::isfinite(*value);
}

int CodeOf(double value, int* mantissa) {
  const double rounded = std::round(value * 10.0) / 10.0;
  const int whole = static_cast<int>(std::trunc(rounded));
  *mantissa = static_cast<int>(std::lround((rounded - whole) * 10.0));
  return whole;
}

}  // namespace

std::variant<Block, GcodeError> ParseBlock(std::string_view line, const ParseOptions& options) {
  Block b;
  // Modal-group bits, to catch two commands of one group (error:21).
  enum Group { kMotion, kPlane, kDistance, kArcDistance, kFeedMode, kUnits, kNonModal, kToolLength,
               kWcs, kPathControl, kCutter, kStop, kSpindle, kCoolant, kOverride, kGroupCount };
  bool groups[kGroupCount] = {};
  auto take_group = [&](Group g) -> bool {
    if (groups[g]) return false;
    groups[g] = true;
    return true;
  };
  std::array<bool, 26> seen{};
  size_t i = 0;
  while (i < line.size()) {
    const char letter = line[i];
    if (letter < 'A' || letter > 'Z') return Err(1, std::string("expected a command letter at '") + letter + "'");
    ++i;
    double value = 0.0;
    if (!ReadNumber(line, i, &value)) return Err(2, std::string("bad number after '") + letter + "'");
    int mantissa = 0;
    if ((letter == 'G' || letter == 'M') && !(std::fabs(value) < 1000.0)) {
      return Err(20, std::string("unsupported command ") + letter + " with value beyond 1000");
    }
    if (letter == 'G') {
      const int code = CodeOf(value, &mantissa);
      Group group = kMotion;
      int stored = code;
      bool mantissa_ok = false;
      switch (code) {
        case 0: case 1: case 2: case 3: case 80: group = kMotion; break;
        case 38:
          if (mantissa < 2 || mantissa > 5) return Err(20, "G38." + std::to_string(mantissa) + " is not supported");
          group = kMotion;
          stored = 380 + mantissa;
          mantissa_ok = true;
          break;
        case 17: case 18: case 19: group = kPlane; break;
        case 90: case 91:
          if (mantissa == 1) {
            if (code == 90) return Err(20, "G90.1 (absolute arc centres) is not supported");
            group = kArcDistance;
            stored = 911;
            mantissa_ok = true;
          } else {
            group = kDistance;
          }
          break;
        case 93: case 94: group = kFeedMode; break;
        case 20: case 21: group = kUnits; break;
        case 4: case 10: case 53: group = kNonModal; break;
        case 28: case 30: case 92:
          group = kNonModal;
          if (mantissa == 1) {
            stored = code * 10 + 1;
            mantissa_ok = true;
          }
          break;
        case 43:
          if (mantissa != 1) return Err(20, "only G43.1 tool length offsets are supported");
          group = kToolLength;
          stored = 431;
          mantissa_ok = true;
          break;
        case 49: group = kToolLength; break;
        case 54: case 55: case 56: case 57: case 58: case 59:
          if (mantissa != 0) return Err(29, "G59.x work coordinate systems are not supported");
          group = kWcs;
          break;
        case 61: group = kPathControl; break;
        case 40: group = kCutter; break;
        default: return Err(20, "unsupported G-code G" + std::to_string(code));
      }
      if (mantissa != 0 && !mantissa_ok) return Err(23, "G" + std::to_string(code) + " takes no decimal part");
      if (!take_group(group)) return Err(21, "two G-codes of one modal group");
      switch (group) {
        case kMotion: b.motion = stored; break;
        case kPlane: b.plane = stored; break;
        case kDistance: b.distance = stored; break;
        case kArcDistance: b.arc_distance = stored; break;
        case kFeedMode: b.feed_mode = stored; break;
        case kUnits: b.units = stored; break;
        case kNonModal: b.non_modal = stored; break;
        case kToolLength: b.tool_length = stored; break;
        case kWcs: b.wcs = stored; break;
        default: break;
      }
      continue;
    }
    if (letter == 'M') {
      const int code = CodeOf(value, &mantissa);
      if (mantissa != 0) return Err(23, "M-codes take no decimal part");
      Group group = kStop;
      switch (code) {
        case 0: case 1: case 2: case 30: group = kStop; b.program_flow = code; break;
        case 3: case 4: case 5: group = kSpindle; b.spindle = code; break;
        case 7: case 8: case 9: group = kCoolant; b.coolant.push_back(code); break;
        case 56: group = kOverride; break;
        case 62: case 63: case 64: case 65:
          if (!options.allow_aux_outputs) return Err(20, "M" + std::to_string(code) + " is not supported by GRBL 1.1");
          b.aux.push_back(code);
          continue;  // several aux M-codes may share a block
        default: return Err(20, "unsupported M-code M" + std::to_string(code));
      }
      if (!take_group(group)) return Err(21, "two M-codes of one modal group");
      continue;
    }
    // Value words.
    if (seen[letter - 'A']) return Err(25, std::string("word '") + letter + "' repeated");
    seen[letter - 'A'] = true;
    const int axis = AxisIndex(letter);
    if (axis >= 0) {
      if (axis >= options.axis_count) return Err(20, std::string("no ") + letter + " axis on this controller");
      b.axes[axis] = value;
      continue;
    }
    switch (letter) {
      case 'F':
        if (value < 0) return Err(4, "negative feed rate");
        b.f = value;
        break;
      case 'I': b.ijk[0] = value; break;
      case 'J': b.ijk[1] = value; break;
      case 'K': b.ijk[2] = value; break;
      case 'L':
        if (value < 0) return Err(4, "negative L");
        b.l = value;
        break;
      case 'N':
        if (value < 0) return Err(4, "negative line number");
        if (value > 9999999) return Err(27, "line number beyond 9999999");
        if (value != std::trunc(value)) return Err(23, "line number must be whole");
        b.line_number = static_cast<long>(value);
        break;
      case 'P':
        if (value < 0) return Err(4, "negative P");
        b.p = value;
        break;
      case 'R': b.r = value; break;
      case 'S':
        if (value < 0) return Err(4, "negative spindle speed");
        b.s = value;
        break;
      case 'T':
        if (value < 0) return Err(4, "negative tool number");
        if (value > 255) return Err(38, "tool number beyond 255");
        b.t = value;
        break;
      default:
        return Err(20, std::string("unsupported word '") + letter + "'");
    }
  }
  return b;
}

Interpreter::Interpreter(AxisSetup setup) : setup_(std::move(setup)) {}

void Interpreter::ResetModal() {
  motion_ = 0;
  plane_ = 17;
  inches_ = false;
  absolute_ = true;
  inverse_time_ = false;
  wcs_ = 0;
  feed_ = 0.0;
  spindle_speed_ = 0.0;
  spindle_ = 5;
  mist_ = false;
  flood_ = false;
  // GRBL keeps G92 offsets across a reset unless compiled otherwise; the tool offset clears.
  tool_length_offset_ = 0.0;
}

AxisValues Interpreter::WorkOffset() const {
  AxisValues o{};
  for (int i = 0; i < setup_.axis_count; ++i) o[i] = wcs_offsets_[wcs_][i] + g92_[i];
  if (setup_.axis_count > 2) o[2] += tool_length_offset_;
  return o;
}

void Interpreter::SetCoordinateSystem(int index, const AxisValues& offset) {
  if (index >= 0 && index < 6) wcs_offsets_[index] = offset;
}

void Interpreter::SetWorkOffset(const AxisValues& wco) {
  g92_ = AxisValues{};
  wcs_offsets_[wcs_] = wco;
  if (setup_.axis_count > 2) wcs_offsets_[wcs_][2] -= tool_length_offset_;
}

void Interpreter::SetStoredPosition(int which, const AxisValues& machine_position) {
  (which == 28 ? g28_ : g30_) = machine_position;
}

double Interpreter::ToMachineUnits(int axis, double value) const {
  return (inches_ && !setup_.rotary[axis]) ? value * kMmPerInch : value;
}

std::optional<GcodeError> Interpreter::CheckLimits(const std::vector<Segment>& segments, int code) const {
  if (!setup_.soft_limits) return std::nullopt;
  for (const Segment& s : segments) {
    for (int a = 0; a < setup_.axis_count; ++a) {
      const double v = s.target[a];
      // A hair of tolerance so a target printed with 3 decimals at the limit is accepted.
      if (v < setup_.travel_min[a] - 1e-6 || v > setup_.travel_max[a] + 1e-6) {
        auto num = [](double x) {
          char buffer[32];
          std::snprintf(buffer, sizeof(buffer), "%.3f", x);
          return std::string(buffer);
        };
        return Err(code, std::string("target ") + "XYZABCUVW"[a] + "=" + num(v) + " is outside the travel [" +
                             num(setup_.travel_min[a]) + ", " + num(setup_.travel_max[a]) + "]");
      }
    }
  }
  return std::nullopt;
}

namespace {

// Rapid rate along a move: the largest feed that keeps every axis within its maximum rate.
double RapidRate(const AxisSetup& setup, const AxisValues& from, const AxisValues& to) {
  double length_sq = 0.0;
  for (int a = 0; a < setup.axis_count; ++a) length_sq += (to[a] - from[a]) * (to[a] - from[a]);
  const double length = std::sqrt(length_sq);
  if (length <= 0.0) return 0.0;
  double rate = 1e300;
  for (int a = 0; a < setup.axis_count; ++a) {
    const double share = std::fabs(to[a] - from[a]) / length;
    if (share > 1e-12) rate = std::min(rate, setup.max_rate[a] / share);
  }
  return rate;
}

}  // namespace

std::variant<Execution, GcodeError> Interpreter::ArcSegments(const Block& block, const AxisValues& target,
                                                             bool clockwise, Execution& ex) const {
  int a0 = 0, a1 = 1;
  int ij0 = 0, ij1 = 1;
  if (plane_ == 18) {  // ZX plane
    a0 = 2; a1 = 0; ij0 = 2; ij1 = 0;
  } else if (plane_ == 19) {  // YZ plane
    a0 = 1; a1 = 2; ij0 = 1; ij1 = 2;
  }
  if (a0 >= setup_.axis_count || a1 >= setup_.axis_count) return Err(32, "arc plane axis missing");
  if (!block.axes[a0] && !block.axes[a1]) return Err(32, "arc needs an axis word in the plane");
  const double x0 = position_[a0], y0 = position_[a1];
  const double x1 = target[a0], y1 = target[a1];
  double cx = 0.0, cy = 0.0;
  if (block.r) {
    const double r = ToMachineUnits(a0, *block.r);
    const double dx = x1 - x0, dy = y1 - y0;
    const double d2 = dx * dx + dy * dy;
    if (d2 < 1e-18) return Err(33, "arc end point equals its start");
    double h2 = 4.0 * r * r - d2;
    if (h2 < 0.0) return Err(33, "arc radius too small for the end point");
    double h = -std::sqrt(h2) / std::sqrt(d2);
    if (!clockwise) h = -h;
    if (r < 0.0) h = -h;  // negative R: the long way round
    cx = x0 + 0.5 * (dx - dy * h);
    cy = y0 + 0.5 * (dy + dx * h);
  } else {
    if (!block.ijk[ij0] && !block.ijk[ij1]) return Err(35, "arc needs an I/J/K offset in the plane");
    cx = x0 + ToMachineUnits(a0, block.ijk[ij0].value_or(0.0));
    cy = y0 + ToMachineUnits(a1, block.ijk[ij1].value_or(0.0));
    const double r0 = std::hypot(x0 - cx, y0 - cy);
    const double r1 = std::hypot(x1 - cx, y1 - cy);
    // GRBL: error if the end radius differs by more than 0.5 mm and 0.1 % (error:33).
    if (std::fabs(r1 - r0) > 0.005 && std::fabs(r1 - r0) > 0.001 * r0) {
      return Err(33, "arc end point is not on the circle");
    }
  }
  const double radius = std::hypot(x0 - cx, y0 - cy);
  if (radius < 1e-9) return Err(33, "arc radius is zero");
  if (!std::isfinite(radius) || radius > 1e7) return Err(33, "arc radius is too large");
  double start = std::atan2(y0 - cy, x0 - cx);
  double end = std::atan2(y1 - cy, x1 - cx);
  double sweep = end - start;
  if (clockwise) {
    if (sweep >= -1e-12) sweep -= 2.0 * M_PI;
  } else {
    if (sweep <= 1e-12) sweep += 2.0 * M_PI;
  }
  const double tol = std::max(setup_.arc_tolerance_mm, 1e-6);
  const double step = 2.0 * std::acos(std::max(-1.0, 1.0 - tol / radius));
  int n = static_cast<int>(std::ceil(std::fabs(sweep) / std::max(step, 1e-6)));
  n = std::clamp(n, 1, 4000);
  for (int k = 1; k <= n; ++k) {
    Segment s;
    const double t = static_cast<double>(k) / n;
    s.target = position_;
    for (int a = 0; a < setup_.axis_count; ++a) {
      if (a != a0 && a != a1) s.target[a] = position_[a] + t * (target[a] - position_[a]);
    }
    if (k == n) {
      s.target[a0] = x1;
      s.target[a1] = y1;
    } else {
      s.target[a0] = cx + radius * std::cos(start + t * sweep);
      s.target[a1] = cy + radius * std::sin(start + t * sweep);
    }
    s.feed = feed_;
    s.line_number = block.line_number.value_or(0);
    ex.segments.push_back(s);
  }
  return ex;
}

std::variant<Execution, GcodeError> Interpreter::Execute(const Block& block) {
  Interpreter next = *this;  // commit only on success
  Execution ex;
  // Order of execution as in GRBL's gc_execute_line: feed mode, feed, spindle speed, tool,
  // spindle, coolant, dwell, plane, units, offsets, distance, non-modal, motion, program flow.
  if (block.feed_mode) next.inverse_time_ = *block.feed_mode == 93;
  if (block.units) next.inches_ = *block.units == 20;
  if (block.distance) next.absolute_ = *block.distance == 90;
  if (block.plane) next.plane_ = *block.plane;
  if (block.wcs) next.wcs_ = *block.wcs - 54;
  if (block.f) {
    next.feed_ = next.inches_ ? *block.f * kMmPerInch : *block.f;
  } else if (next.inverse_time_) {
    next.feed_ = 0.0;  // inverse time needs F on every motion block
  }
  if (block.s) next.spindle_speed_ = *block.s;

  const bool has_axes = [&] {
    for (int a = 0; a < kMaxAxes; ++a) {
      if (block.axes[a]) return true;
    }
    return false;
  }();
  const int non_modal = block.non_modal.value_or(-1);
  const bool axis_non_modal = non_modal == 10 || non_modal == 28 || non_modal == 30 || non_modal == 92;
  if (block.motion && axis_non_modal && has_axes && *block.motion != 80) {
    return Err(24, "two commands in the block need the axis words");
  }
  if (block.motion) next.motion_ = *block.motion;
  // Motion mode G80 with axis words and no non-modal command to use them.
  if (next.motion_ == 80 && has_axes && !axis_non_modal) return Err(31, "axis words with no command to use them");
  if (non_modal == 53 && !(next.motion_ == 0 || next.motion_ == 1)) return Err(30, "G53 needs G0 or G1");
  if (non_modal == 4) {
    if (!block.p) return Err(28, "G4 needs a P value (seconds)");
    ex.dwell_s = *block.p;
    ex.synchronise = true;
  } else if (block.p && non_modal != 10) {
    return Err(36, "unused P word");
  }
  if (block.l && non_modal != 10) return Err(36, "unused L word");
  const bool arc_mode = next.motion_ == 2 || next.motion_ == 3;
  if (block.r && !(arc_mode && has_axes)) return Err(36, "unused R word");
  if ((block.ijk[0] || block.ijk[1] || block.ijk[2]) && !(arc_mode && has_axes)) {
    return Err(36, "unused I/J/K words");
  }

  // Spindle, coolant, aux outputs: GRBL synchronises (waits for motion to end) before them.
  if (block.spindle) {
    next.spindle_ = *block.spindle;
    ex.spindle = next.spindle_;
    ex.synchronise = true;
  }
  if (block.s && next.spindle_ != 5) ex.synchronise = true;
  ex.spindle_speed = next.spindle_speed_;
  for (int c : block.coolant) {
    if (c == 7) next.mist_ = true;
    if (c == 8) next.flood_ = true;
    if (c == 9) next.mist_ = next.flood_ = false;
    ex.coolant_changed = true;
    ex.synchronise = true;
  }
  for (int m : block.aux) {
    // M62/M63 switch with the next motion, M64/M65 at once; both need P (the output number).
    if (!block.p) return Err(28, "M" + std::to_string(m) + " needs P (output number)");
    if (*block.p > 255 || *block.p != std::trunc(*block.p)) return Err(20, "output number must be 0..255");
    ex.aux_changes.emplace_back(static_cast<int>(*block.p), m == 62 || m == 64);
    ex.synchronise = true;
  }
  if (!block.aux.empty() && non_modal == 4) return Err(36, "P used by both M6x and G4");
  ex.mist = next.mist_;
  ex.flood = next.flood_;

  if (block.tool_length) {
    if (*block.tool_length == 49) {
      next.tool_length_offset_ = 0.0;
    } else {
      if (!block.axes[2]) return Err(37, "G43.1 needs a Z value");
      for (int a = 0; a < kMaxAxes; ++a) {
        if (a != 2 && block.axes[a]) return Err(37, "G43.1 applies to Z only");
      }
      next.tool_length_offset_ = next.ToMachineUnits(2, *block.axes[2]);
      *this = next;
      return ex;  // the Z word was the offset, not a motion
    }
  }

  // Targets in machine coordinates.
  const AxisValues offset = next.WorkOffset();
  AxisValues target = next.position_;
  for (int a = 0; a < setup_.axis_count; ++a) {
    if (!block.axes[a]) continue;
    const double v = next.ToMachineUnits(a, *block.axes[a]);
    if (non_modal == 53) {
      target[a] = v;
    } else if (next.absolute_) {
      target[a] = v + offset[a];
    } else {
      target[a] = next.position_[a] + v;
    }
  }

  switch (non_modal) {
    case 10: {
      if (!block.l || !block.p) return Err(28, "G10 needs L and P");
      if (*block.l != 2.0 && *block.l != 20.0) return Err(20, "G10 supports L2 and L20");
      const int l = static_cast<int>(*block.l);
      if (*block.p > 6 || *block.p != std::trunc(*block.p)) return Err(29, "G10 P must be 0..6");
      if (!has_axes) return Err(26, "G10 needs axis words");
      const int index = *block.p == 0 ? next.wcs_ : static_cast<int>(*block.p) - 1;
      for (int a = 0; a < setup_.axis_count; ++a) {
        if (!block.axes[a]) continue;
        const double v = next.ToMachineUnits(a, *block.axes[a]);
        // L2: the offset itself; L20: so that the current position reads v.
        next.wcs_offsets_[index][a] = (l == 2) ? v : next.position_[a] - v - next.g92_[a];
      }
      ex.synchronise = true;
      *this = next;
      return ex;
    }
    case 92: {
      if (!has_axes) return Err(26, "G92 needs axis words");
      for (int a = 0; a < setup_.axis_count; ++a) {
        if (!block.axes[a]) continue;
        const double v = next.ToMachineUnits(a, *block.axes[a]);
        next.g92_[a] = next.position_[a] - next.wcs_offsets_[next.wcs_][a] - v;
      }
      *this = next;
      return ex;
    }
    case 921:
      next.g92_ = AxisValues{};
      *this = next;
      return ex;
    case 28:
    case 30: {
      // Optional intermediate point (in the current mode), then the stored position.
      if (has_axes) {
        Segment mid;
        mid.target = target;
        mid.rapid = true;
        mid.feed = RapidRate(setup_, next.position_, target);
        mid.line_number = block.line_number.value_or(0);
        ex.segments.push_back(mid);
      }
      const AxisValues& stored = non_modal == 28 ? next.g28_ : next.g30_;
      Segment home;
      home.target = has_axes ? target : next.position_;
      for (int a = 0; a < setup_.axis_count; ++a) {
        if (!has_axes || block.axes[a]) home.target[a] = stored[a];
      }
      home.rapid = true;
      home.feed = RapidRate(setup_, has_axes ? target : next.position_, home.target);
      home.line_number = block.line_number.value_or(0);
      ex.segments.push_back(home);
      if (auto e = CheckLimits(ex.segments, -2)) return *e;
      next.position_ = home.target;
      *this = next;
      return ex;
    }
    case 281:
    case 301:
      (non_modal == 281 ? next.g28_ : next.g30_) = next.position_;
      *this = next;
      return ex;
    default:
      break;
  }

  if (has_axes) {
    switch (next.motion_) {
      case 0:
      case 1: {
        if (next.motion_ == 1 && next.feed_ <= 0.0) return Err(22, "feed rate not set (F)");
        Segment s;
        s.target = target;
        s.rapid = next.motion_ == 0;
        s.feed = s.rapid ? RapidRate(setup_, next.position_, target) : next.feed_;
        s.line_number = block.line_number.value_or(0);
        ex.segments.push_back(s);
        break;
      }
      case 2:
      case 3: {
        if (next.feed_ <= 0.0) return Err(22, "feed rate not set (F)");
        auto arc = next.ArcSegments(block, target, next.motion_ == 2, ex);
        if (std::holds_alternative<GcodeError>(arc)) return std::get<GcodeError>(arc);
        ex = std::get<Execution>(arc);
        break;
      }
      case 382: case 383: case 384: case 385: {
        if (next.feed_ <= 0.0) return Err(22, "feed rate not set (F)");
        Segment s;
        s.target = target;
        s.feed = next.feed_;
        s.line_number = block.line_number.value_or(0);
        ex.segments.push_back(s);
        ex.probe = true;
        break;
      }
      default:
        break;
    }
    if (auto e = CheckLimits(ex.segments, -2)) return *e;
    if (!ex.segments.empty()) next.position_ = ex.segments.back().target;
  }
  if (next.inverse_time_ && !ex.segments.empty() && !block.f) return Err(22, "G93 needs F on every motion");

  if (block.program_flow) {
    ex.program_flow = *block.program_flow;
    ex.synchronise = true;
    if (*block.program_flow == 2 || *block.program_flow == 30) {
      // M2/M30 restore GRBL's program-end modal defaults.
      next.motion_ = 1;
      next.plane_ = 17;
      next.absolute_ = true;
      next.inverse_time_ = false;
      next.wcs_ = 0;
      next.spindle_ = 5;
      next.mist_ = next.flood_ = false;
      ex.spindle = 5;
      ex.coolant_changed = true;
      ex.mist = ex.flood = false;
    }
  }
  *this = next;
  return ex;
}

std::variant<Execution, GcodeError> Interpreter::ExecuteJog(std::string_view jog_words) {
  auto parsed = ParseBlock(jog_words, setup_.parse);
  if (std::holds_alternative<GcodeError>(parsed)) {
    GcodeError e = std::get<GcodeError>(parsed);
    if (e.grbl_code == 20 || e.grbl_code == 21) e.grbl_code = 16;
    return e;
  }
  const Block& b = std::get<Block>(parsed);
  // Only G20/G21, G90/G91, G53, N, F and axis words are allowed in a jog (error:16).
  if (b.motion || b.plane || b.feed_mode || b.wcs || b.tool_length || b.program_flow || b.spindle ||
      !b.coolant.empty() || !b.aux.empty() || b.s || b.t || b.p || b.r || b.l || b.ijk[0] ||
      b.ijk[1] || b.ijk[2] || b.arc_distance || (b.non_modal && *b.non_modal != 53)) {
    return Err(16, "jog allows only G20/G21, G90/G91, G53, N, F and axis words");
  }
  if (!b.f) return Err(22, "jog needs F");
  bool has_axes = false;
  for (int a = 0; a < kMaxAxes; ++a) has_axes = has_axes || b.axes[a].has_value();
  if (!has_axes) return Err(26, "jog needs axis words");
  const bool inches = b.units ? *b.units == 20 : inches_;
  const bool absolute = b.distance ? *b.distance == 90 : absolute_;
  const AxisValues offset = WorkOffset();
  Segment s;
  s.target = position_;
  for (int a = 0; a < setup_.axis_count; ++a) {
    if (!b.axes[a]) continue;
    const double v = (inches && !setup_.rotary[a]) ? *b.axes[a] * kMmPerInch : *b.axes[a];
    if (b.non_modal) {
      s.target[a] = v;
    } else if (absolute) {
      s.target[a] = v + offset[a];
    } else {
      s.target[a] = position_[a] + v;
    }
  }
  s.feed = inches ? *b.f * kMmPerInch : *b.f;
  if (s.feed <= 0.0) return Err(22, "jog feed must be positive");
  s.line_number = b.line_number.value_or(0);
  Execution ex;
  ex.segments.push_back(s);
  if (auto e = CheckLimits(ex.segments, 15)) return *e;
  position_ = s.target;
  return ex;
}

std::string Interpreter::ParserStateText() const {
  auto num = [](double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.0f", v);
    return std::string(buffer);
  };
  std::string s = "G" + std::to_string(motion_ >= 380 ? 38 : motion_);
  if (motion_ >= 380) s += "." + std::to_string(motion_ - 380);
  s += " G" + std::to_string(54 + wcs_);
  s += " G" + std::to_string(plane_);
  s += inches_ ? " G20" : " G21";
  s += absolute_ ? " G90" : " G91";
  s += inverse_time_ ? " G93" : " G94";
  s += " M" + std::to_string(spindle_);
  if (mist_) s += " M7";
  if (flood_) s += " M8";
  if (!mist_ && !flood_) s += " M9";
  s += " T0 F" + num(inches_ ? feed_ / kMmPerInch : feed_) + " S" + num(spindle_speed_);
  return s;
}

std::string Interpreter::ModalPreamble() const {
  char feed[32];
  std::snprintf(feed, sizeof(feed), "%.3f", inches_ ? feed_ / kMmPerInch : feed_);
  std::string s = std::string(inches_ ? "G20" : "G21") + (absolute_ ? "G90" : "G91") +
                  (inverse_time_ ? "G93" : "G94") + "G" + std::to_string(plane_) + "G" +
                  std::to_string(54 + wcs_);
  if (feed_ > 0.0 && !inverse_time_) s += std::string("F") + feed;
  return s;
}

}  // namespace anthesis::robot::gcode
