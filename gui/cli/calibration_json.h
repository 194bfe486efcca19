// JSON forms of calibration results for the calibrate / calib / bench calib commands
// (field by field in docs/json/calibrate.md and docs/json/calib-show.md).
#pragma once

#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "calibration/calibration_job.h"
#include "calibration/camera_file.h"
#include "calibration/camera_model.h"

namespace anthesis::cli {

// {"model", "image_width", "image_height", "fx", "fy", "cx", "cy", "distortion": {...},
//  "hfov_deg", "vfov_deg"}
nlohmann::json CameraJson(const calibration::CameraModel& camera);

// {"fx": {"value", "std_dev"}, ...} in IntrinsicNames order (std_dev null when unknown).
nlohmann::json ParametersJson(const std::vector<calibration::ParameterEstimate>& parameters);

// One camera's report; `view_extras` (by input index) adds detection facts to per_view.
nlohmann::json CameraReportJson(const calibration::CameraReport& report,
                                const std::map<int, nlohmann::json>& view_extras = {});

nlohmann::json StereoJson(const calibration::StereoCalibration& stereo);

// What `calib show --json` prints.
nlohmann::json CalibrationFileJson(const calibration::CalibrationFile& file);

// Field of view across the image (degrees) through the lens model, NaN for no size.
double FieldOfViewDeg(const calibration::CameraModel& camera, bool horizontal);

}  // namespace anthesis::cli
