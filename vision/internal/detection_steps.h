// DetectFlowers in steps, so that a locator can spread one frame's (or two frames') regions
// over the cores and overlap the frame-wide step with other work: StartDetection (checks,
// segmentation, chrysanthemum stamens, regions), then DetectRegionFlowers for each region, in
// any order and on any thread (each region's flowers depend on that region alone), then
// FinishDetection. DetectFlowers is exactly these steps run one after the other.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/timing.h"
#include "vision/detector.h"
#include "vision/flower_regions.h"
#include "vision/stamen.h"

namespace anthesis::vision::internal {

// A frame's detection after its frame-wide step.
struct DetectionStart {
  DetectionResult result;               // mask, stamen mask and the timings so far; no flowers yet
  std::optional<StamenResult> stamens;  // chrysanthemum: the stamen regions
  RegionSet regions;                    // the flower regions, whose flowers are still to find
  Stopwatch total;                      // started with the call (DetectionResult::total_ms)
};

// Checks, segmentation, stamens and regions of `image_bgr` (errors as DetectFlowers).
Expected<DetectionStart> StartDetection(const cv::Mat& image_bgr, const DetectorOptions& options);

// The flowers of region `index` of start.regions (its split parts' or its own), in the order
// DetectFlowers lists them before sorting. Moves that region's contour out: call once per
// region. Safe to call for different regions of one start on different threads.
Expected<std::vector<FlowerDetection>> DetectRegionFlowers(const cv::Mat& image_bgr, DetectionStart& start,
                                                           size_t index, const DetectorOptions& options);

// The result from every region's flowers (per_region[i] = region i's, as DetectRegionFlowers
// gave them): sorted by decreasing area and numbered, as DetectFlowers returns them.
// keypoints_ms: the wall time of the per-region step (the "keypoints" timing).
DetectionResult FinishDetection(DetectionStart&& start, std::vector<std::vector<FlowerDetection>>&& per_region,
                                double keypoints_ms);

// A cost estimate of region `index` for scheduling (its bounding box's pixels).
double RegionWork(const DetectionStart& start, size_t index);

// DetectFlowers of each of `images` (with options[i]), the same results, with every frame's
// regions spread over `threads` threads (0 = all cores: RunStagedJobs, largest regions first),
// and beside the frames' first steps the `side_steps` (work that does not need the detections,
// such as rectifying the pair). Errors: the first frame's first, as DetectFlowers gives them.
Expected<std::vector<DetectionResult>> DetectFlowersOnCores(const std::vector<cv::Mat>& images,
                                                            const std::vector<const DetectorOptions*>& options,
                                                            int threads,
                                                            const std::vector<std::function<void()>>& side_steps = {});

}  // namespace anthesis::vision::internal
