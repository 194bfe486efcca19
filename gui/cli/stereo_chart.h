// Small charts drawn with OpenCV for the stereo benchmark reports: grouped bars (a value per
// method per scene) and lines (series of x/y points), with axes, ticks, labels and a legend.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace anthesis::cli {

struct BarGroup {
  std::string label;           // e.g. the scene
  std::vector<double> values;  // one per series; NaN = no bar
};

struct ChartSeries {
  std::string label;
  std::vector<cv::Point2d> points;  // lines: sorted by x
};

struct ChartStyle {
  std::string title;
  std::string x_label;
  std::string y_label;
  cv::Size size{900, 520};
  double y_min = 0.0;            // the y axis starts here (bars start at 0)
  double y_max = 0.0;            // <= y_min: from the data
  std::vector<double> reference_lines;  // horizontal dashed lines (targets), y values
  std::vector<std::string> reference_labels;
};

// CV_8UC3 pictures.
cv::Mat DrawBarChart(const std::vector<std::string>& series_labels, const std::vector<BarGroup>& groups,
                     const ChartStyle& style);
cv::Mat DrawLineChart(const std::vector<ChartSeries>& series, const ChartStyle& style);

}  // namespace anthesis::cli
