#include "gui/app/action.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace anthesis::gui {

namespace {

// Parameter type names and text parsing, one overload per field type.
const char* TypeName(const std::string&) { return "text"; }
const char* TypeName(const bool&) { return "bool"; }
const char* TypeName(const double&) { return "number"; }
const char* TypeName(const int&) { return "integer"; }

Status ParseValue(const std::string& text, std::string& out) {
  out = text;
  return Status::Ok();
}
Status ParseValue(const std::string& text, bool& out) {
  if (text == "true" || text == "1" || text == "on" || text == "yes") {
    out = true;
  } else if (text == "false" || text == "0" || text == "off" || text == "no") {
    out = false;
  } else {
    return MakeError(ErrorCode::kInvalidArgument, "expects true or false, got '" + text + "'");
  }
  return Status::Ok();
}
Status ParseValue(const std::string& text, double& out) {
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(value)) {
    return MakeError(ErrorCode::kInvalidArgument, "expects a finite number, got '" + text + "'");
  }
  out = value;
  return Status::Ok();
}
Status ParseValue(const std::string& text, int& out) {
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE ||
      value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
    return MakeError(ErrorCode::kInvalidArgument, "expects an integer, got '" + text + "'");
  }
  out = static_cast<int>(value);
  return Status::Ok();
}

template <typename T>
ActionInfo InfoOf() {
  ActionInfo info{T::kName, T::kHelp, {}};
  T action{};
  action.Fields([&](const char* name, auto& field, Need need, const char* help) {
    info.params.push_back({name, TypeName(field), need == Need::kRequired, help});
  });
  return info;
}

template <typename T>
Expected<Action> Build(const ActionArgs& args) {
  T action{};
  std::vector<std::string> names;
  action.Fields([&](const char* name, auto&, Need, const char*) { names.emplace_back(name); });
  if (args.positional.size() > names.size()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(T::kName) + " takes at most " + std::to_string(names.size()) +
                         " argument(s), got " + std::to_string(args.positional.size()));
  }
  // Which text goes to which parameter: positional ones in order, then the named ones.
  std::vector<std::pair<std::string, std::string>> given;
  for (size_t i = 0; i < args.positional.size(); ++i) given.emplace_back(names[i], args.positional[i]);
  for (const auto& [key, value] : args.named) {
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      std::string hint;
      if (!names.empty()) hint = " (parameters: ";
      for (size_t i = 0; i < names.size(); ++i) hint += (i ? ", " : "") + names[i];
      if (!names.empty()) hint += ")";
      return MakeError(ErrorCode::kInvalidArgument,
                       std::string(T::kName) + " has no parameter '" + key + "'" + hint);
    }
    for (const auto& [done_key, unused] : given) {
      if (done_key == key) {
        return MakeError(ErrorCode::kInvalidArgument,
                         std::string(T::kName) + ": parameter '" + key + "' given twice");
      }
    }
    given.emplace_back(key, value);
  }
  Status status;
  action.Fields([&](const char* name, auto& field, Need need, const char*) {
    if (!status.ok()) return;
    for (const auto& [key, value] : given) {
      if (key != name) continue;
      const Status parsed = ParseValue(value, field);
      if (!parsed.ok()) {
        status = MakeError(ErrorCode::kInvalidArgument,
                           std::string(T::kName) + ": " + name + " " + parsed.error().message);
      }
      return;
    }
    if (need == Need::kRequired) {
      status = MakeError(ErrorCode::kInvalidArgument,
                         std::string(T::kName) + ": missing required parameter '" + name + "'");
    }
  });
  if (!status.ok()) return status.error();
  return Action(std::move(action));
}

template <size_t... I>
std::vector<ActionInfo> Catalogue(std::index_sequence<I...>) {
  return {InfoOf<std::variant_alternative_t<I, Action>>()...};
}

using Builder = Expected<Action> (*)(const ActionArgs&);
template <size_t... I>
std::vector<std::pair<std::string, Builder>> Builders(std::index_sequence<I...>) {
  return {{std::variant_alternative_t<I, Action>::kName, &Build<std::variant_alternative_t<I, Action>>}...};
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string ActionName(const Action& action) {
  return std::visit([](const auto& a) { return std::string(std::decay_t<decltype(a)>::kName); },
                    action);
}

nlohmann::json ActionToJson(const Action& action) {
  return std::visit(
      [](auto a) {
        nlohmann::json out = {{"action", std::decay_t<decltype(a)>::kName}};
        a.Fields([&](const char* name, auto& field, Need, const char*) { out[name] = field; });
        return out;
      },
      action);
}

std::vector<ActionInfo> ActionCatalogue() {
  return Catalogue(std::make_index_sequence<std::variant_size_v<Action>>{});
}

Expected<Action> MakeAction(const std::string& name, const ActionArgs& args) {
  static const auto builders = Builders(std::make_index_sequence<std::variant_size_v<Action>>{});
  std::vector<std::string> names;
  for (const auto& [builder_name, builder] : builders) {
    if (builder_name == name) return builder(args);
    names.push_back(builder_name);
  }
  return MakeError(ErrorCode::kNotFound, "unknown action '" + name + "' (did you mean '" +
                                             NearestName(name, names) + "'?)");
}

std::string NearestName(const std::string& name, const std::vector<std::string>& names) {
  std::string best;
  size_t best_distance = std::numeric_limits<size_t>::max();
  for (const auto& candidate : names) {
    const size_t d = EditDistance(name, candidate);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  }
  return best;
}

}  // namespace anthesis::gui
