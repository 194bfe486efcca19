#include "vision/detection_matching.h"

#include <algorithm>
#include <map>
#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"

namespace anthesis::vision {

Expected<MatchResult> MatchDetections(const DetectionResult& result, const cv::Mat& truth_instances,
                                      double min_iou) {
  if (!(min_iou > 0.0 && min_iou <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "min_iou must be in (0, 1]");
  }
  if (truth_instances.empty() || (truth_instances.type() != CV_16UC1 && truth_instances.type() != CV_32SC1)) {
    return MakeError(ErrorCode::kInvalidArgument, "truth instances must be a CV_16UC1 or CV_32SC1 label image");
  }
  if (!result.mask.empty()) {
    ANTHESIS_RETURN_IF_ERROR(CheckSameSize(result.mask, truth_instances, "detection mask and truth instances"));
  }
  try {
    cv::Mat truth;
    truth_instances.convertTo(truth, CV_32S);
    // Pixel count of every truth label.
    std::map<int, int> truth_area;
    for (int y = 0; y < truth.rows; ++y) {
      const int* t = truth.ptr<int>(y);
      for (int x = 0; x < truth.cols; ++x) {
        if (t[x] > 0) ++truth_area[t[x]];
      }
    }
    struct Candidate {
      int detection;
      int label;
      double iou;
    };
    std::vector<Candidate> candidates;
    for (size_t d = 0; d < result.flowers.size(); ++d) {
      const auto& f = result.flowers[d];
      if (f.contour.empty()) continue;
      const cv::Rect box = f.bbox & cv::Rect(0, 0, truth.cols, truth.rows);
      if (box.area() <= 0) continue;
      cv::Mat region = cv::Mat::zeros(box.size(), CV_8UC1);
      cv::drawContours(region, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(255), cv::FILLED,
                       cv::LINE_8, cv::noArray(), INT_MAX, -box.tl());
      if (!result.mask.empty()) region &= result.mask(box);
      std::map<int, int> overlap;
      int area = 0;
      for (int y = 0; y < box.height; ++y) {
        const uint8_t* r = region.ptr<uint8_t>(y);
        const int* t = truth.ptr<int>(y + box.y) + box.x;
        for (int x = 0; x < box.width; ++x) {
          if (r[x] == 0) continue;
          ++area;
          if (t[x] > 0) ++overlap[t[x]];
        }
      }
      for (const auto& [label, inter] : overlap) {
        const double iou = inter / static_cast<double>(area + truth_area[label] - inter);
        if (iou >= min_iou) candidates.push_back({static_cast<int>(d), label, iou});
      }
    }
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) { return a.iou > b.iou; });
    MatchResult out;
    std::vector<bool> used_detection(result.flowers.size(), false);
    std::map<int, bool> used_label;
    for (const auto& c : candidates) {
      if (used_detection[c.detection] || used_label[c.label]) continue;
      used_detection[c.detection] = true;
      used_label[c.label] = true;
      out.matches.push_back({c.detection, c.label, c.iou});
    }
    for (size_t d = 0; d < result.flowers.size(); ++d) {
      if (!used_detection[d]) out.unmatched_detections.push_back(static_cast<int>(d));
    }
    for (const auto& [label, area] : truth_area) {
      if (!used_label[label]) out.unmatched_truth_labels.push_back(label);
    }
    return out;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("detection matching failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
