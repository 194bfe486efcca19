// `{name}` placeholders in end-effector line templates ("G4 P{pulse_s}"). A plain scanner: no
// std::regex (slow, and g++ 12 warns inside it under the sanitizer build).
#pragma once

#include <cctype>
#include <string>
#include <string_view>
#include <vector>

namespace anthesis::robot::internal {

struct Placeholder {
  size_t position = 0;  // of the '{'
  size_t length = 0;    // including both braces
  std::string name;
};

inline std::vector<Placeholder> FindPlaceholders(std::string_view text) {
  std::vector<Placeholder> found;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '{') continue;
    size_t j = i + 1;
    auto ident = [](char c, bool first) {
      const auto u = static_cast<unsigned char>(c);
      return std::isalpha(u) || c == '_' || (!first && std::isdigit(u));
    };
    if (j >= text.size() || !ident(text[j], true)) continue;
    while (j < text.size() && ident(text[j], false)) ++j;
    if (j >= text.size() || text[j] != '}') continue;
    found.push_back({i, j + 1 - i, std::string(text.substr(i + 1, j - i - 1))});
    i = j;
  }
  return found;
}

}  // namespace anthesis::robot::internal
