// JSON helpers shared by the state views' dumps: numbers that may be NaN (not yet solved) are
// written as null, which JSON can carry and NaN cannot.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace anthesis::gui {

inline nlohmann::json Number(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr); }

inline nlohmann::json Vector(const Eigen::Vector3d& v) { return {Number(v.x()), Number(v.y()), Number(v.z())}; }

}  // namespace anthesis::gui
