// JSON forms of the 2D vision results, shared by `segment`, `detect`, `demo` and the vision
// benchmarks (documented field by field in docs/json/segment.md and docs/json/detect.md).
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "vision/detector.h"
#include "vision/segmentation.h"
#include "vision/stage_timings.h"

namespace anthesis::cli {

// {"stage": ms, ..., "total": ms}; total = the given wall-clock total, or the sum when < 0.
nlohmann::json TimingsJson(const vision::StageTimings& timings, double total_ms = -1.0);

// A number, or null when it is NaN/infinite (JSON has no NaN).
nlohmann::json NumberOrNull(double value);

nlohmann::json PointJson(const cv::Point2d& p);

// The silhouette-moment growth axis of one flower (null when it was not estimated).
nlohmann::json GrowthJson(const vision::GrowthAxis& growth);

nlohmann::json FlowerJson(const vision::FlowerDetection& flower, bool with_contour = true);

// Everything the segmentation reports except the mask pixels.
nlohmann::json SegmentationJson(const vision::SegmentationResult& result);

}  // namespace anthesis::cli
