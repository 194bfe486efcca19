// Small PNG plots drawn with OpenCV for the benchmark reports: histograms with a marker line
// (e.g. the 5 degree orientation threshold) and bar charts comparing methods.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace anthesis::cli {

struct HistogramPlot {
  std::string title;
  std::string x_label;
  double lo = 0.0;                // left edge of the first bin
  double hi = 1.0;                // right edge of the last bin; values above go in the last bin
  int bins = 20;
  std::optional<double> marker;   // vertical line at this value (e.g. a tolerance)
  std::string marker_label;
  cv::Size size{640, 360};
};

// A histogram of values (NaN values are skipped). Returns a CV_8UC3 image.
cv::Mat PlotHistogram(const std::vector<double>& values, const HistogramPlot& plot);

struct Bar {
  std::string label;
  double value = 0.0;
};

// Horizontal bars with their values printed, on a [0, max_value] axis. Returns CV_8UC3.
cv::Mat PlotBars(const std::vector<Bar>& bars, const std::string& title, double max_value,
                 cv::Size size = {640, 320});

// Tiles images (resized to tile_width, keeping aspect) into a grid `columns` wide.
cv::Mat Montage(const std::vector<cv::Mat>& images, int columns, int tile_width);

}  // namespace anthesis::cli
