#include "vision/internal/components.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace anthesis::vision::internal {

std::vector<ComponentStats> LabelComponents(const cv::Mat& mask, int connectivity, cv::Mat& labels) {
  const int n = cv::connectedComponents(mask, labels, connectivity, CV_32S);
  std::vector<ComponentStats> stats(n);
  for (int i = 1; i < n; ++i) {
    stats[i].min_x = mask.cols;
    stats[i].min_y = mask.rows;
  }
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x) {
      // Background runs (most of a flower image) skipped eight labels at a time.
      while (x + 8 <= labels.cols &&
             (l[x] | l[x + 1] | l[x + 2] | l[x + 3] | l[x + 4] | l[x + 5] | l[x + 6] | l[x + 7]) == 0) {
        x += 8;
      }
      if (x >= labels.cols) break;
      if (l[x] == 0) continue;
      ComponentStats& s = stats[l[x]];
      ++s.area;
      s.min_x = std::min(s.min_x, x);
      s.max_x = std::max(s.max_x, x);
      s.min_y = std::min(s.min_y, y);
      s.max_y = std::max(s.max_y, y);
      s.sum_x += x;
      s.sum_y += y;
    }
  }
  return stats;
}

}  // namespace anthesis::vision::internal
