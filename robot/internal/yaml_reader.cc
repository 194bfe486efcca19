#include "robot/internal/yaml_reader.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <Eigen/Geometry>

namespace anthesis::robot::internal {

namespace {
constexpr double kDegToRad = M_PI / 180.0;
}

std::optional<double> YamlReader::ParseFinite(const std::string& text) {
  if (text.empty()) return std::nullopt;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(begin, &end);
  if (end == begin || errno == ERANGE) return std::nullopt;
  while (*end == ' ' || *end == '\t') ++end;
  if (*end != '\0' || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::string YamlReader::FieldPath(const std::string& key) const {
  if (key.empty()) return path_;
  if (path_.empty()) return key;
  return path_ + "." + key;
}

Error YamlReader::Fail(const std::string& key, const std::string& message) const {
  std::string where = source_;
  YAML::Node at = node_;
  if (!key.empty() && node_.IsMap() && node_[key]) at = node_[key];
  const YAML::Mark mark = at.Mark();
  if (mark.line >= 0) {
    where.push_back(':');
    where.append(std::to_string(mark.line + 1));
  }
  std::string text = where;
  text.append(": ").append(FieldPath(key)).append(": ").append(message);
  return MakeError(ErrorCode::kParseError, std::move(text));
}

bool YamlReader::Has(const std::string& key) const {
  return node_.IsMap() && node_[key] && !node_[key].IsNull();
}

Expected<YAML::Node> YamlReader::Child(const std::string& key) const {
  if (!node_.IsMap()) return Fail("", "expected a map of fields");
  const YAML::Node child = node_[key];
  if (!child || child.IsNull()) return Fail(key, "missing");
  return child;
}

Expected<YamlReader> YamlReader::Map(const std::string& key) const {
  auto child = Child(key);
  if (!child.ok()) return child.error();
  if (!child->IsMap()) return Fail(key, "expected a map of fields");
  return YamlReader(*child, source_, FieldPath(key));
}

Expected<std::vector<YamlReader>> YamlReader::Sequence(const std::string& key) const {
  auto child = Child(key);
  if (!child.ok()) return child.error();
  if (!child->IsSequence()) return Fail(key, "expected a list");
  std::vector<YamlReader> items;
  for (size_t i = 0; i < child->size(); ++i) {
    items.emplace_back((*child)[i], source_, FieldPath(key) + "[" + std::to_string(i) + "]");
  }
  return items;
}

std::vector<std::string> YamlReader::Keys() const {
  std::vector<std::string> keys;
  if (!node_.IsMap()) return keys;
  for (const auto& item : node_) keys.push_back(item.first.as<std::string>());
  return keys;
}

Expected<std::string> YamlReader::String(const std::string& key) const {
  auto child = Child(key);
  if (!child.ok()) return child.error();
  if (!child->IsScalar()) return Fail(key, "expected a text value");
  return child->Scalar();
}

Expected<double> YamlReader::ScalarNumber(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) return Fail(key, "expected a number");
  const auto value = ParseFinite(node.Scalar());
  if (!value) return Fail(key, "expected a finite number, got '" + node.Scalar() + "'");
  return *value;
}

Expected<double> YamlReader::Number(const std::string& key) const {
  auto child = Child(key);
  if (!child.ok()) return child.error();
  return ScalarNumber(*child, key);
}

Expected<int> YamlReader::Integer(const std::string& key) const {
  auto value = Number(key);
  if (!value.ok()) return value.error();
  if (*value != std::floor(*value) || std::fabs(*value) > 2e9) {
    return Fail(key, "expected a whole number, got " + node_[key].Scalar());
  }
  return static_cast<int>(*value);
}

Expected<bool> YamlReader::Bool(const std::string& key) const {
  auto text = String(key);
  if (!text.ok()) return text.error();
  if (*text == "true" || *text == "yes" || *text == "on") return true;
  if (*text == "false" || *text == "no" || *text == "off") return false;
  return Fail(key, "expected true or false, got '" + *text + "'");
}

Expected<std::vector<double>> YamlReader::Numbers(const std::string& key, int expected_count) const {
  auto child = Child(key);
  if (!child.ok()) return child.error();
  if (!child->IsSequence()) return Fail(key, "expected a list of numbers");
  if (expected_count >= 0 && static_cast<int>(child->size()) != expected_count) {
    return Fail(key, "expected " + std::to_string(expected_count) + " numbers, got " +
                         std::to_string(child->size()));
  }
  std::vector<double> values;
  for (size_t i = 0; i < child->size(); ++i) {
    auto v = ScalarNumber((*child)[i], key + "[" + std::to_string(i) + "]");
    if (!v.ok()) return v.error();
    values.push_back(*v);
  }
  return values;
}

Expected<std::vector<std::string>> YamlReader::Strings(const std::string& key) const {
  auto child = Child(key);
  if (!child.ok()) return child.error();
  if (!child->IsSequence()) return Fail(key, "expected a list of text values");
  std::vector<std::string> values;
  for (size_t i = 0; i < child->size(); ++i) {
    if (!(*child)[i].IsScalar()) return Fail(key, "item " + std::to_string(i) + " is not text");
    values.push_back((*child)[i].Scalar());
  }
  return values;
}

Expected<std::string> YamlReader::String(const std::string& key, const std::string& fallback) const {
  if (!Has(key)) return fallback;
  return String(key);
}
Expected<double> YamlReader::Number(const std::string& key, double fallback) const {
  if (!Has(key)) return fallback;
  return Number(key);
}
Expected<int> YamlReader::Integer(const std::string& key, int fallback) const {
  if (!Has(key)) return fallback;
  return Integer(key);
}
Expected<bool> YamlReader::Bool(const std::string& key, bool fallback) const {
  if (!Has(key)) return fallback;
  return Bool(key);
}

Status YamlReader::OnlyKeys(const std::set<std::string>& allowed) const {
  for (const auto& key : Keys()) {
    if (allowed.count(key) == 0) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      return Fail(key, "unknown field (expected one of: " + list + ")");
    }
  }
  return Status::Ok();
}

Expected<Rigid3> YamlReader::Transform(const std::string& key) const {
  auto map = Map(key);
  if (!map.ok()) return map.error();
  ANTHESIS_RETURN_IF_ERROR(
      map->OnlyKeys({"translation_mm", "rotation_rpy_deg", "rotation_quat_wxyz", "rotation_matrix"}));
  auto t = map->Numbers("translation_mm", 3);
  if (!t.ok()) return t.error();
  const int forms = int(map->Has("rotation_rpy_deg")) + int(map->Has("rotation_quat_wxyz")) +
                    int(map->Has("rotation_matrix"));
  if (forms != 1) {
    return map->Fail("", "give exactly one of rotation_rpy_deg, rotation_quat_wxyz, rotation_matrix");
  }
  const Eigen::Vector3d translation((*t)[0], (*t)[1], (*t)[2]);
  if (map->Has("rotation_rpy_deg")) {
    auto rpy = map->Numbers("rotation_rpy_deg", 3);
    if (!rpy.ok()) return rpy.error();
    const Eigen::Matrix3d r =
        (Eigen::AngleAxisd((*rpy)[2] * kDegToRad, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd((*rpy)[1] * kDegToRad, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd((*rpy)[0] * kDegToRad, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    return Rigid3(r, translation);
  }
  if (map->Has("rotation_quat_wxyz")) {
    auto q = map->Numbers("rotation_quat_wxyz", 4);
    if (!q.ok()) return q.error();
    const Eigen::Quaterniond quat((*q)[0], (*q)[1], (*q)[2], (*q)[3]);
    if (std::fabs(quat.norm() - 1.0) > 1e-3) {
      return map->Fail("rotation_quat_wxyz", "not a unit quaternion (norm " +
                                                 std::to_string(quat.norm()) + ")");
    }
    return Rigid3(quat, translation);
  }
  auto rows = map->Sequence("rotation_matrix");
  if (!rows.ok()) return rows.error();
  if (rows->size() != 3) return map->Fail("rotation_matrix", "expected 3 rows");
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    const YAML::Node row = (*rows)[i].node();
    if (!row.IsSequence() || row.size() != 3) {
      return map->Fail("rotation_matrix", "row " + std::to_string(i) + " needs 3 numbers");
    }
    for (int j = 0; j < 3; ++j) {
      const auto v = row[j].IsScalar() ? ParseFinite(row[j].Scalar()) : std::nullopt;
      if (!v) return map->Fail("rotation_matrix", "row " + std::to_string(i) + " has a bad number");
      r(i, j) = *v;
    }
  }
  const double orthogonality = (r * r.transpose() - Eigen::Matrix3d::Identity()).norm();
  if (orthogonality > 1e-3 || r.determinant() < 0.0) {
    return map->Fail("rotation_matrix", "not a rotation (orthonormal, determinant +1)");
  }
  return Rigid3(r, translation);
}

}  // namespace anthesis::robot::internal
