// Strict YAML field access with errors that name the file, the line and the field's path
// ("harvester.yaml:31: controllers.gantry.axes[1].max: expected a finite number, got '.nan'").
// Every getter returns an Expected; unknown keys can be rejected so typos do not pass silently.
#pragma once

#include <optional>
#include <set>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "calibration/base/expected.h"
#include "calibration/rigid3.h"

namespace anthesis::robot::internal {

class YamlReader {
 public:
  YamlReader(YAML::Node node, std::string source, std::string path)
      : node_(std::move(node)), source_(std::move(source)), path_(std::move(path)) {}

  const YAML::Node& node() const { return node_; }
  const std::string& path() const { return path_; }
  bool Has(const std::string& key) const;

  // A child map/sequence element as a reader (error if missing or of the wrong kind).
  Expected<YamlReader> Map(const std::string& key) const;
  Expected<std::vector<YamlReader>> Sequence(const std::string& key) const;
  std::vector<std::string> Keys() const;  // of a map, in file order

  Expected<std::string> String(const std::string& key) const;
  Expected<double> Number(const std::string& key) const;
  Expected<int> Integer(const std::string& key) const;
  Expected<bool> Bool(const std::string& key) const;
  Expected<std::vector<double>> Numbers(const std::string& key, int expected_count = -1) const;
  Expected<std::vector<std::string>> Strings(const std::string& key) const;
  // translation_mm + one of rotation_rpy_deg / rotation_quat_wxyz / rotation_matrix.
  Expected<Rigid3> Transform(const std::string& key) const;

  // Optional variants: the default when the key is absent, an error when it is malformed.
  Expected<std::string> String(const std::string& key, const std::string& fallback) const;
  Expected<double> Number(const std::string& key, double fallback) const;
  Expected<int> Integer(const std::string& key, int fallback) const;
  Expected<bool> Bool(const std::string& key, bool fallback) const;

  // Error when the map has a key outside `allowed`.
  Status OnlyKeys(const std::set<std::string>& allowed) const;

  // "<source>:<line>: <path>.<key>: <message>"
  Error Fail(const std::string& key, const std::string& message) const;

  // A scalar's text as a finite double (rejects NaN, inf, trailing junk).
  static std::optional<double> ParseFinite(const std::string& text);

 private:
  std::string FieldPath(const std::string& key) const;
  Expected<YAML::Node> Child(const std::string& key) const;
  Expected<double> ScalarNumber(const YAML::Node& node, const std::string& key) const;

  YAML::Node node_;
  std::string source_;
  std::string path_;
};

}  // namespace anthesis::robot::internal
