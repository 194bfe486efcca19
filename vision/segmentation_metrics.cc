#include "vision/segmentation_metrics.h"

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

void FillRatios(PixelScores& s) {
  const double tp = static_cast<double>(s.true_positives);
  s.precision = s.true_positives + s.false_positives > 0 ? tp / (tp + s.false_positives) : 0.0;
  s.recall = s.true_positives + s.false_negatives > 0 ? tp / (tp + s.false_negatives) : 0.0;
  s.f1 = s.precision + s.recall > 0.0 ? 2.0 * s.precision * s.recall / (s.precision + s.recall) : 0.0;
}

}  // namespace

Expected<PixelScores> ScoreMask(const cv::Mat& predicted, const cv::Mat& truth, const cv::Mat& ignore) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(predicted, CV_8UC1, "predicted mask"));
  ANTHESIS_RETURN_IF_ERROR(CheckImage(truth, CV_8UC1, "truth mask"));
  ANTHESIS_RETURN_IF_ERROR(CheckSameSize(predicted, truth, "predicted and truth masks"));
  if (!ignore.empty()) {
    ANTHESIS_RETURN_IF_ERROR(CheckImage(ignore, CV_8UC1, "ignore mask"));
    ANTHESIS_RETURN_IF_ERROR(CheckSameSize(predicted, ignore, "predicted and ignore masks"));
  }
  PixelScores s;
  for (int y = 0; y < predicted.rows; ++y) {
    const uint8_t* p = predicted.ptr<uint8_t>(y);
    const uint8_t* t = truth.ptr<uint8_t>(y);
    const uint8_t* g = ignore.empty() ? nullptr : ignore.ptr<uint8_t>(y);
    for (int x = 0; x < predicted.cols; ++x) {
      if (g != nullptr && g[x] != 0) continue;
      const bool pred = p[x] != 0;
      const bool flower = t[x] != 0;
      if (pred && flower) ++s.true_positives;
      else if (pred) ++s.false_positives;
      else if (flower) ++s.false_negatives;
      else ++s.true_negatives;
    }
  }
  FillRatios(s);
  return s;
}

PixelScores MeanScores(const std::vector<PixelScores>& scores) {
  PixelScores mean;
  if (scores.empty()) return mean;
  for (const auto& s : scores) {
    mean.true_positives += s.true_positives;
    mean.false_positives += s.false_positives;
    mean.false_negatives += s.false_negatives;
    mean.true_negatives += s.true_negatives;
    mean.precision += s.precision;
    mean.recall += s.recall;
    mean.f1 += s.f1;
  }
  const double n = static_cast<double>(scores.size());
  mean.precision /= n;
  mean.recall /= n;
  mean.f1 /= n;
  return mean;
}

}  // namespace anthesis::vision
