#include "gui/cli/stereo_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace anthesis::cli {

namespace {

const cv::Scalar kColours[] = {{200, 120, 40}, {40, 150, 240}, {60, 170, 60}, {40, 40, 210},
                               {160, 80, 160}, {30, 180, 200}, {120, 120, 120}, {0, 100, 180}};
const cv::Scalar kInk(40, 40, 40);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

struct Frame {
  cv::Rect plot;
  double y_lo = 0;
  double y_hi = 1;
  double x_lo = 0;
  double x_hi = 1;
  int Y(double v) const { return plot.br().y - static_cast<int>(std::lround((v - y_lo) / (y_hi - y_lo) * plot.height)); }
  int X(double v) const { return plot.x + static_cast<int>(std::lround((v - x_lo) / (x_hi - x_lo) * plot.width)); }
};

std::string Format(double v) {
  char buffer[32];
  const double a = std::abs(v);
  std::snprintf(buffer, sizeof(buffer), a >= 100 || v == std::round(v) ? "%.0f" : a >= 10 ? "%.1f" : "%.2f", v);
  return buffer;
}

// A "nice" tick step for the range.
double NiceStep(double range) {
  const double raw = range / 6.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(std::max(raw, 1e-12))));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (raw <= m * magnitude) return m * magnitude;
  }
  return 10.0 * magnitude;
}

void PutText(cv::Mat& image, const std::string& text, cv::Point at, double scale = 0.45, int thickness = 1,
             bool centred = false) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  if (centred) at.x -= size.width / 2;
  cv::putText(image, text, at, kFont, scale, kInk, thickness, cv::LINE_AA);
}

cv::Mat Canvas(const ChartStyle& style, Frame& frame) {
  cv::Mat image(style.size, CV_8UC3, cv::Scalar(255, 255, 255));
  frame.plot = cv::Rect(70, 45, style.size.width - 70 - 250, style.size.height - 45 - 60);
  PutText(image, style.title, {style.size.width / 2, 25}, 0.6, 1, true);
  PutText(image, style.x_label, {frame.plot.x + frame.plot.width / 2, style.size.height - 15}, 0.45, 1, true);
  // Vertical y label, drawn rotated.
  int baseline = 0;
  const cv::Size text = cv::getTextSize(style.y_label, kFont, 0.45, 1, &baseline);
  cv::Mat label(text.height + baseline + 4, text.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(label, style.y_label, {2, text.height + 1}, kFont, 0.45, kInk, 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int y0 = std::max(0, frame.plot.y + frame.plot.height / 2 - rotated.rows / 2);
  if (y0 + rotated.rows <= image.rows && rotated.cols + 4 <= image.cols) rotated.copyTo(image(cv::Rect(4, y0, rotated.cols, rotated.rows)));
  return image;
}

void DrawYAxis(cv::Mat& image, const Frame& f) {
  const double step = NiceStep(f.y_hi - f.y_lo);
  for (double v = std::ceil(f.y_lo / step) * step; v <= f.y_hi + 1e-9; v += step) {
    const int y = f.Y(v);
    cv::line(image, {f.plot.x, y}, {f.plot.br().x, y}, cv::Scalar(225, 225, 225), 1);
    PutText(image, Format(v), {f.plot.x - 8 - 7 * static_cast<int>(Format(v).size()), y + 4}, 0.4);
  }
  cv::rectangle(image, f.plot, kInk, 1);
}

void DrawReferences(cv::Mat& image, const Frame& f, const ChartStyle& style) {
  for (size_t i = 0; i < style.reference_lines.size(); ++i) {
    const int y = f.Y(style.reference_lines[i]);
    if (y < f.plot.y || y > f.plot.br().y) continue;
    for (int x = f.plot.x; x < f.plot.br().x; x += 12) {
      cv::line(image, {x, y}, {std::min(x + 6, f.plot.br().x), y}, cv::Scalar(0, 0, 200), 1);
    }
    if (i < style.reference_labels.size()) {
      cv::putText(image, style.reference_labels[i], {f.plot.x + 6, y - 4}, kFont, 0.4, cv::Scalar(0, 0, 200), 1,
                  cv::LINE_AA);
    }
  }
}

void DrawLegend(cv::Mat& image, const Frame& f, const std::vector<std::string>& labels) {
  int y = f.plot.y + 10;
  for (size_t i = 0; i < labels.size(); ++i) {
    const cv::Scalar c = kColours[i % std::size(kColours)];
    cv::rectangle(image, cv::Rect(f.plot.br().x + 15, y - 9, 14, 10), c, cv::FILLED);
    // Long labels get a smaller font rather than running off the picture.
    const int room = image.cols - (f.plot.br().x + 35) - 4;
    double scale = 0.42;
    int baseline = 0;
    while (scale > 0.3 && cv::getTextSize(labels[i], kFont, scale, 1, &baseline).width > room) scale -= 0.02;
    PutText(image, labels[i], {f.plot.br().x + 35, y}, scale);
    y += 20;
  }
}

void Range(const ChartStyle& style, double lo, double hi, Frame& f) {
  f.y_lo = style.y_min;
  f.y_hi = style.y_max > style.y_min ? style.y_max : std::max(hi, lo) * 1.1;
  for (double r : style.reference_lines) f.y_hi = std::max(f.y_hi, r * 1.1);
  if (!(f.y_hi > f.y_lo)) f.y_hi = f.y_lo + 1.0;
}

}  // namespace

cv::Mat DrawBarChart(const std::vector<std::string>& series_labels, const std::vector<BarGroup>& groups,
                     const ChartStyle& style) {
  Frame f;
  cv::Mat image = Canvas(style, f);
  double hi = 0.0;
  for (const BarGroup& g : groups) {
    for (double v : g.values) {
      if (std::isfinite(v)) hi = std::max(hi, v);
    }
  }
  Range(style, 0.0, hi, f);
  DrawYAxis(image, f);
  const int n_groups = std::max<int>(1, static_cast<int>(groups.size()));
  const int n_series = std::max<int>(1, static_cast<int>(series_labels.size()));
  const double group_width = static_cast<double>(f.plot.width) / n_groups;
  const double bar_width = group_width * 0.8 / n_series;
  for (int g = 0; g < static_cast<int>(groups.size()); ++g) {
    const double x0 = f.plot.x + g * group_width + group_width * 0.1;
    for (int s = 0; s < static_cast<int>(groups[g].values.size()) && s < n_series; ++s) {
      const double v = groups[g].values[s];
      if (!std::isfinite(v)) continue;
      const int left = static_cast<int>(x0 + s * bar_width);
      const int top = std::max(f.plot.y, f.Y(v));
      cv::rectangle(image, cv::Rect(cv::Point(left, top), cv::Point(static_cast<int>(left + bar_width - 2), f.Y(f.y_lo))),
                    kColours[s % std::size(kColours)], cv::FILLED);
      PutText(image, Format(v), {static_cast<int>(left + bar_width / 2), top - 4}, 0.32, 1, true);
    }
    PutText(image, groups[g].label, {static_cast<int>(x0 + group_width * 0.4), f.plot.br().y + 18}, 0.45, 1, true);
  }
  DrawReferences(image, f, style);
  DrawLegend(image, f, series_labels);
  return image;
}

cv::Mat DrawLineChart(const std::vector<ChartSeries>& series, const ChartStyle& style) {
  Frame f;
  cv::Mat image = Canvas(style, f);
  double lo = 0.0;
  double hi = 0.0;
  double x_lo = 1e300;
  double x_hi = -1e300;
  for (const ChartSeries& s : series) {
    for (const cv::Point2d& p : s.points) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      hi = std::max(hi, p.y);
      lo = std::min(lo, p.y);
      x_lo = std::min(x_lo, p.x);
      x_hi = std::max(x_hi, p.x);
    }
  }
  if (!(x_hi > x_lo)) {
    x_lo = 0.0;
    x_hi = 1.0;
  }
  const double pad = (x_hi - x_lo) * 0.03;
  f.x_lo = x_lo - pad;
  f.x_hi = x_hi + pad;
  Range(style, lo, hi, f);
  DrawYAxis(image, f);
  const double step = NiceStep(f.x_hi - f.x_lo);
  for (double v = std::ceil(f.x_lo / step) * step; v <= f.x_hi + 1e-9; v += step) {
    const int x = f.X(v);
    cv::line(image, {x, f.plot.br().y}, {x, f.plot.br().y + 4}, kInk, 1);
    PutText(image, Format(v), {x, f.plot.br().y + 18}, 0.4, 1, true);
  }
  std::vector<std::string> labels;
  for (size_t i = 0; i < series.size(); ++i) {
    labels.push_back(series[i].label);
    const cv::Scalar c = kColours[i % std::size(kColours)];
    std::vector<cv::Point> pts;
    for (const cv::Point2d& p : series[i].points) {
      if (std::isfinite(p.x) && std::isfinite(p.y)) {
        pts.emplace_back(f.X(p.x), std::clamp(f.Y(p.y), f.plot.y, f.plot.br().y));
      }
    }
    if (pts.size() >= 2) cv::polylines(image, pts, false, c, 2, cv::LINE_AA);
    for (const cv::Point& p : pts) cv::circle(image, p, 3, c, cv::FILLED, cv::LINE_AA);
  }
  DrawReferences(image, f, style);
  DrawLegend(image, f, labels);
  return image;
}

}  // namespace anthesis::cli
