// The two flower species the station knows, after the two papers.
#pragma once

#include <string>

#include "calibration/base/expected.h"

namespace anthesis::vision {

enum class Species {
  kCantaloupe,     // paper C: five yellow petals, darker pistil; pollination
  kChrysanthemum,  // paper H: white petals, yellow stamen disc; picking
};

inline const char* SpeciesName(Species species) {
  return species == Species::kCantaloupe ? "cantaloupe" : "chrysanthemum";
}

inline Expected<Species> ParseSpecies(const std::string& name) {
  if (name == "cantaloupe") return Species::kCantaloupe;
  if (name == "chrysanthemum") return Species::kChrysanthemum;
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown species '" + name + "' (use cantaloupe or chrysanthemum)");
}

}  // namespace anthesis::vision
