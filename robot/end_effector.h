// End-effectors as GRBL accessory M-code sequences with G4 dwell timings, from the rig profile:
// the pollen spray nozzle (valve on/off, timed pulse) and the picking head (claws, suction, air
// cylinder). Lines are validated when the effector is built (only accessory M-codes and dwells,
// every {parameter} known, no motion), so a run never discovers a typo halfway through.
//
// GRBL synchronises before every accessory M-code and before G4: the `ok` of such a line means
// it has happened, which is what makes the actions' execution observable and resumable.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "calibration/base/expected.h"
#include "robot/rig_profile.h"

namespace anthesis::robot {

// Accessory outputs as GRBL switches them (M9 clears both coolant outputs, M5 the spindle).
struct AccessoryState {
  int spindle = 5;          // 3 (cw), 4 (ccw) or 5 (off)
  double spindle_speed = 0.0;
  bool flood = false;       // M8
  bool mist = false;        // M7
  uint32_t aux = 0;         // M62-M65 outputs (grblHAL, FluidNC)
  // Applies one prepared line's accessory words.
  void Apply(const std::string& prepared_line);
  bool operator==(const AccessoryState& o) const {
    return spindle == o.spindle && flood == o.flood && mist == o.mist && aux == o.aux;
  }
};

class EndEffector {
 public:
  using Parameters = std::map<std::string, double>;

  static Expected<EndEffector> Create(const EndEffectorProfile& profile);

  const EndEffectorProfile& profile() const { return profile_; }
  std::vector<std::string> ActionNames() const;
  std::vector<std::string> SequenceNames() const;

  // The lines of an action, with the profile's parameters (overridden by `overrides`, e.g. a
  // longer pulse) substituted. Errors for unknown actions, unknown or negative parameters.
  Expected<std::vector<std::string>> ActionLines(const std::string& action, const Parameters& overrides = {}) const;
  // A named sequence's actions one after the other.
  Expected<std::vector<std::string>> SequenceLines(const std::string& sequence, const Parameters& overrides = {}) const;
  // Time the lines take by their dwells alone (seconds).
  static double DwellSeconds(const std::vector<std::string>& lines);
  // What the outputs are after running `lines` from `start`.
  static AccessoryState After(const std::vector<std::string>& lines, AccessoryState start = {});

 private:
  explicit EndEffector(EndEffectorProfile profile) : profile_(std::move(profile)) {}
  Expected<std::string> Expand(const std::string& line, const Parameters& parameters) const;

  EndEffectorProfile profile_;
};

}  // namespace anthesis::robot
