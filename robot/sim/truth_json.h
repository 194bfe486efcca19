// Ground truth as JSON (the format `anthesis scene render` writes; docs/json/scene.md documents
// every field with its unit), and reading it back, so tools and tests can consume rendered views.
#pragma once

#include <nlohmann/json.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"
#include "robot/sim/renderer.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim {

nlohmann::json CameraModelToJson(const calibration::CameraModel& camera);
Expected<calibration::CameraModel> CameraModelFromJson(const nlohmann::json& json);

// {"rotation_wxyz": [w, x, y, z], "translation_mm": [x, y, z], "matrix": 4x4 row-major}
nlohmann::json PoseToJson(const Rigid3& pose);
Expected<Rigid3> PoseFromJson(const nlohmann::json& json);

nlohmann::json FlowerTruthToJson(const FlowerViewTruth& flower);
nlohmann::json ViewTruthToJson(const ViewTruth& truth);
Expected<ViewTruth> ViewTruthFromJson(const nlohmann::json& json);

// The scene's conditions (light and sensor), for the record.
nlohmann::json ConditionsToJson(const World& world);

}  // namespace anthesis::robot::sim
