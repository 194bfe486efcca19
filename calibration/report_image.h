// A calibration report as a picture (people would rather look than read): per-view error
// bars worst first, the coverage heat map with every corner, the residual cloud with its
// outliers, and the projection uncertainty map, one row per camera. Drawn with OpenCV.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/board_observation.h"
#include "calibration/calibration_job.h"

namespace anthesis::calibration {

// `left_views` (and `right_views` for stereo) are the views the report was solved from, in
// the same order. Returns an 8-bit BGR image.
Expected<cv::Mat> RenderReportImage(const CalibrationReport& report, const std::vector<BoardObservation>& left_views,
                                    const std::vector<BoardObservation>& right_views = {},
                                    const std::string& title = "Anthesis calibration");

// A value-to-colour strip for single maps (the GUI shows the heat map and uncertainty map
// live): CV_32F/CV_64F map -> BGR image of `size` with a TURBO colour map, max = `max_value`
// (0: the map's own maximum).
cv::Mat ColourMap(const cv::Mat& values, cv::Size size, double max_value = 0.0);

}  // namespace anthesis::calibration
