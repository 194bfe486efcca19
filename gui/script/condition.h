// Conditions on the state dump, as scripts write them: `rig.gantry.state == Idle`,
// `camera.flowers.size >= 3`, `tasks_finished[-1].status == done`.
//
// A path is dot-separated keys into the JSON dump; `[i]` indexes an array (negative from the
// end) and a final `.size` gives the length of an array, object or string.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "calibration/base/expected.h"

namespace anthesis::gui {

enum class CompareOp { kEqual, kNotEqual, kLess, kLessEqual, kGreater, kGreaterEqual };

struct Condition {
  std::string path;
  CompareOp op = CompareOp::kEqual;
  std::string value;  // as written; compared as a number when both sides are numbers

  std::string ToString() const;
};

Expected<CompareOp> ParseCompareOp(const std::string& text);
const char* CompareOpText(CompareOp op);

// The node a path names, or nullopt (with the reason in `why`) when it does not exist.
std::optional<nlohmann::json> LookupPath(const nlohmann::json& root, const std::string& path,
                                         std::string* why = nullptr);

// Whether the condition holds on `root`; the description says what was found, for errors
// ("rig.gantry.state is \"Alarm\", wanted == Idle").
struct ConditionResult {
  bool holds = false;
  std::string description;
};
ConditionResult Evaluate(const Condition& condition, const nlohmann::json& root);

}  // namespace anthesis::gui
