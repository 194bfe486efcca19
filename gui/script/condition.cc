#include "gui/script/condition.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace anthesis::gui {

namespace {

std::optional<double> AsNumber(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE) return std::nullopt;
  return value;
}

// The node as the text a script compares it with: strings bare, the rest as JSON.
std::string AsText(const nlohmann::json& node) {
  if (node.is_string()) return node.get<std::string>();
  return node.dump();
}

}  // namespace

Expected<CompareOp> ParseCompareOp(const std::string& text) {
  if (text == "==") return CompareOp::kEqual;
  if (text == "!=") return CompareOp::kNotEqual;
  if (text == "<") return CompareOp::kLess;
  if (text == "<=") return CompareOp::kLessEqual;
  if (text == ">") return CompareOp::kGreater;
  if (text == ">=") return CompareOp::kGreaterEqual;
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown comparison '" + text + "' (use ==, !=, <, <=, >, >=)");
}

const char* CompareOpText(CompareOp op) {
  switch (op) {
    case CompareOp::kEqual: return "==";
    case CompareOp::kNotEqual: return "!=";
    case CompareOp::kLess: return "<";
    case CompareOp::kLessEqual: return "<=";
    case CompareOp::kGreater: return ">";
    case CompareOp::kGreaterEqual: return ">=";
  }
  return "==";
}

std::string Condition::ToString() const {
  return path + " " + CompareOpText(op) + " " + value;
}

std::optional<nlohmann::json> LookupPath(const nlohmann::json& root, const std::string& path,
                                         std::string* why) {
  const nlohmann::json* node = &root;
  std::string walked;
  size_t i = 0;
  auto fail = [&](const std::string& reason) -> std::optional<nlohmann::json> {
    if (why != nullptr) *why = reason;
    return std::nullopt;
  };
  if (path.empty()) return fail("empty path");
  while (i < path.size()) {
    if (path[i] == '.') {
      ++i;
      continue;
    }
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      if (close == std::string::npos) return fail("missing ']' in '" + path + "'");
      const auto index = AsNumber(path.substr(i + 1, close - i - 1));
      if (!index || std::floor(*index) != *index) return fail("bad index in '" + path + "'");
      if (!node->is_array()) return fail(walked + " is not an array");
      const auto size = static_cast<long>(node->size());
      long k = static_cast<long>(*index);
      if (k < 0) k += size;
      if (k < 0 || k >= size) {
        return fail(walked + " has " + std::to_string(size) + " element(s), no [" +
                    path.substr(i + 1, close - i - 1) + "]");
      }
      node = &(*node)[static_cast<size_t>(k)];
      walked += path.substr(i, close - i + 1);
      i = close + 1;
      continue;
    }
    size_t end = i;
    while (end < path.size() && path[end] != '.' && path[end] != '[') ++end;
    // Keys may hold dots themselves ("settings.camera.show_mask"): prefer the longest run of
    // dotted segments that names a key of this object.
    if (node->is_object()) {
      size_t longest = end;
      size_t probe = end;
      while (probe < path.size() && path[probe] == '.') {
        size_t next = probe + 1;
        while (next < path.size() && path[next] != '.' && path[next] != '[') ++next;
        if (node->contains(path.substr(i, next - i))) longest = next;
        probe = next;
      }
      end = longest;
    }
    const std::string key = path.substr(i, end - i);
    const bool last = end == path.size();
    if (key == "size" && last && (node->is_array() || node->is_object() || node->is_string())) {
      const size_t size = node->is_string() ? node->get<std::string>().size() : node->size();
      return nlohmann::json(size);
    }
    if (!node->is_object()) return fail((walked.empty() ? "the state" : walked) + " is not an object");
    const auto it = node->find(key);
    if (it == node->end()) {
      return fail((walked.empty() ? "the state" : walked) + " has no '" + key + "'");
    }
    node = &*it;
    walked += (walked.empty() ? "" : ".") + key;
    i = end;
  }
  return *node;
}

ConditionResult Evaluate(const Condition& condition, const nlohmann::json& root) {
  std::string why;
  const auto node = LookupPath(root, condition.path, &why);
  if (!node) return {false, why};
  const std::string found = AsText(*node);
  const std::string description =
      condition.path + " is " + node->dump() + ", wanted " + CompareOpText(condition.op) + " " +
      condition.value;
  const auto wanted_number = AsNumber(condition.value);
  const bool node_is_number = node->is_number() || node->is_boolean();
  if (node_is_number && wanted_number) {
    const double have = node->is_boolean() ? (node->get<bool>() ? 1.0 : 0.0) : node->get<double>();
    const double want = *wanted_number;
    bool holds = false;
    switch (condition.op) {
      case CompareOp::kEqual: holds = have == want; break;
      case CompareOp::kNotEqual: holds = have != want; break;
      case CompareOp::kLess: holds = have < want; break;
      case CompareOp::kLessEqual: holds = have <= want; break;
      case CompareOp::kGreater: holds = have > want; break;
      case CompareOp::kGreaterEqual: holds = have >= want; break;
    }
    return {holds, description};
  }
  switch (condition.op) {
    case CompareOp::kEqual: return {found == condition.value, description};
    case CompareOp::kNotEqual: return {found != condition.value, description};
    default:
      return {false, description + " (ordering needs numbers on both sides)"};
  }
}

}  // namespace anthesis::gui
