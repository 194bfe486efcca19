// Matching detected flowers to ground-truth instances for scoring: each detection's region is
// compared with an instance label image (0 = no flower, k = flower k), and pairs are formed
// one-to-one by decreasing intersection over union, down to a minimum IoU.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "vision/detector.h"

namespace anthesis::vision {

struct DetectionMatch {
  int detection_index = -1;  // index into DetectionResult::flowers
  int truth_label = 0;       // instance label in the truth image
  double iou = 0.0;          // of the detection's region and the visible truth instance
};

struct MatchResult {
  std::vector<DetectionMatch> matches;      // one-to-one, by decreasing IoU
  std::vector<int> unmatched_detections;    // indices of detections with no truth partner
  std::vector<int> unmatched_truth_labels;  // truth labels present in the image, unmatched
};

// detections: their regions are taken from result.mask restricted to each flower's contour
// (filled). truth_instances: CV_16UC1 or CV_32SC1 labels, the size of the detected image.
// min_iou in (0, 1]: pairs below it are not matches (0.3 keeps a flower cut in two by a leaf).
Expected<MatchResult> MatchDetections(const DetectionResult& result, const cv::Mat& truth_instances,
                                      double min_iou = 0.3);

}  // namespace anthesis::vision
