// Connected components with per-component statistics in one pass. OpenCV 4.6's
// connectedComponentsWithStats is ~10x slower than its plain labelling on one core (it costs
// ~2 ms on a 640x480 mask), so label with the fast routine and gather the stats ourselves.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace anthesis::vision::internal {

struct ComponentStats {
  int area = 0;
  int min_x = 0;
  int min_y = 0;
  int max_x = -1;
  int max_y = -1;
  double sum_x = 0.0;
  double sum_y = 0.0;

  cv::Rect bbox() const { return {min_x, min_y, max_x - min_x + 1, max_y - min_y + 1}; }
  cv::Point2d centroid() const { return area > 0 ? cv::Point2d(sum_x / area, sum_y / area) : cv::Point2d(); }
};

// Labels the non-zero pixels of mask (CV_8UC1) into labels (CV_32SC1) with the given
// connectivity (4 or 8); returns the stats per label, index 0 = background (not filled in).
std::vector<ComponentStats> LabelComponents(const cv::Mat& mask, int connectivity, cv::Mat& labels);

}  // namespace anthesis::vision::internal
