// Pixel precision / recall / F1 of a predicted flower mask against ground truth, with pixels
// to ignore (the unlabelled band of the real photos, or nothing for rendered scenes).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

struct PixelScores {
  int64_t true_positives = 0;
  int64_t false_positives = 0;
  int64_t false_negatives = 0;
  int64_t true_negatives = 0;
  double precision = 0.0;  // TP / (TP + FP); 0 when nothing was predicted
  double recall = 0.0;     // TP / (TP + FN); 0 when there is no flower in the truth
  double f1 = 0.0;         // 2 P R / (P + R); 0 when P + R = 0
};

// predicted, truth: CV_8UC1, non-zero = flower. ignore: empty or CV_8UC1, non-zero = not scored.
Expected<PixelScores> ScoreMask(const cv::Mat& predicted, const cv::Mat& truth,
                                const cv::Mat& ignore = cv::Mat());

// Mean of per-image precision, recall and F1 (the counts are summed).
PixelScores MeanScores(const std::vector<PixelScores>& scores);

}  // namespace anthesis::vision
