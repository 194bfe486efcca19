#include "gui/cli/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace anthesis::cli {

namespace {

const cv::Scalar kInk(40, 40, 40);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kBar(200, 130, 40);
const cv::Scalar kMarker(40, 40, 220);

std::string Format(double v) {
  char text[32];
  if (std::abs(v) >= 100 || v == std::floor(v)) {
    std::snprintf(text, sizeof(text), "%.0f", v);
  } else {
    std::snprintf(text, sizeof(text), "%.2g", v);
  }
  return text;
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45, int thickness = 1) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, thickness, cv::LINE_AA);
}

}  // namespace

cv::Mat PlotHistogram(const std::vector<double>& values, const HistogramPlot& plot) {
  cv::Mat img(plot.size, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 55;
  const int right = 20;
  const int top = 40;
  const int bottom = 50;
  const cv::Rect area(left, top, plot.size.width - left - right, plot.size.height - top - bottom);
  const int bins = std::max(1, plot.bins);
  const double width = (plot.hi - plot.lo) / bins;
  std::vector<int> counts(bins, 0);
  int n = 0;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    ++n;
    const int b = std::clamp(static_cast<int>(std::floor((v - plot.lo) / width)), 0, bins - 1);
    ++counts[b];
  }
  const int peak = std::max(1, *std::max_element(counts.begin(), counts.end()));
  for (int g = 0; g <= 4; ++g) {
    const int y = area.br().y - g * area.height / 4;
    cv::line(img, {area.x, y}, {area.br().x, y}, kGrid, 1);
    Text(img, Format(peak * g / 4.0), {5, y + 4}, 0.4);
  }
  for (int b = 0; b < bins; ++b) {
    const int x0 = area.x + b * area.width / bins;
    const int x1 = area.x + (b + 1) * area.width / bins - 1;
    const int h = counts[b] * area.height / peak;
    if (h > 0) cv::rectangle(img, cv::Point(x0 + 1, area.br().y - h), cv::Point(x1, area.br().y), kBar, cv::FILLED);
  }
  cv::rectangle(img, area, kInk, 1);
  for (int t = 0; t <= 4; ++t) {
    const int x = area.x + t * area.width / 4;
    Text(img, Format(plot.lo + t * (plot.hi - plot.lo) / 4), {x - 10, area.br().y + 18}, 0.4);
  }
  if (plot.marker) {
    const int x = area.x + static_cast<int>((*plot.marker - plot.lo) / (plot.hi - plot.lo) * area.width);
    if (x >= area.x && x <= area.br().x) {
      cv::line(img, {x, area.y}, {x, area.br().y}, kMarker, 2);
      int within = 0;
      for (double v : values) within += std::isfinite(v) && v <= *plot.marker ? 1 : 0;
      char text[96];
      std::snprintf(text, sizeof(text), "%s: %.1f %% <= %s", plot.marker_label.c_str(),
                    n > 0 ? 100.0 * within / n : 0.0, Format(*plot.marker).c_str());
      cv::putText(img, text, {std::min(x + 6, area.br().x - 220), area.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  kMarker, 1, cv::LINE_AA);
    }
  }
  Text(img, plot.title + "  (n = " + std::to_string(n) + ")", {left, 25}, 0.55, 1);
  Text(img, plot.x_label, {area.x + area.width / 2 - 60, plot.size.height - 12}, 0.45);
  return img;
}

cv::Mat PlotBars(const std::vector<Bar>& bars, const std::string& title, double max_value, cv::Size size) {
  cv::Mat img(size, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 170;
  const int right = 70;
  const int top = 40;
  const int rows = std::max<int>(1, static_cast<int>(bars.size()));
  const int row_h = std::max(14, (size.height - top - 20) / rows);
  Text(img, title, {10, 25}, 0.55);
  const int span = size.width - left - right;
  for (size_t i = 0; i < bars.size(); ++i) {
    const int y = top + static_cast<int>(i) * row_h;
    const double v = std::isfinite(bars[i].value) ? bars[i].value : 0.0;
    const int w = static_cast<int>(std::clamp(v / std::max(max_value, 1e-12), 0.0, 1.0) * span);
    cv::rectangle(img, cv::Point(left, y + 3), cv::Point(left + w, y + row_h - 3), kBar, cv::FILLED);
    Text(img, bars[i].label, {10, y + row_h / 2 + 5});
    char text[32];
    std::snprintf(text, sizeof(text), "%.3f", v);
    Text(img, text, {left + w + 6, y + row_h / 2 + 5});
  }
  cv::line(img, {left, top}, {left, top + rows * row_h}, kInk, 1);
  return img;
}

cv::Mat Montage(const std::vector<cv::Mat>& images, int columns, int tile_width) {
  if (images.empty() || columns < 1 || tile_width < 1) return {};
  int tile_height = 1;
  for (const auto& im : images) {
    if (!im.empty()) tile_height = std::max(tile_height, im.rows * tile_width / std::max(1, im.cols));
  }
  const int rows = (static_cast<int>(images.size()) + columns - 1) / columns;
  cv::Mat out(rows * tile_height, columns * tile_width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].empty()) continue;
    cv::Mat tile;
    cv::resize(images[i], tile, cv::Size(tile_width, images[i].rows * tile_width / images[i].cols), 0, 0,
               cv::INTER_AREA);
    if (tile.type() != CV_8UC3) cv::cvtColor(tile, tile, cv::COLOR_GRAY2BGR);
    const int r = static_cast<int>(i) / columns;
    const int c = static_cast<int>(i) % columns;
    tile.copyTo(out(cv::Rect(c * tile_width, r * tile_height, tile.cols, std::min(tile.rows, tile_height))));
  }
  return out;
}

}  // namespace anthesis::cli
