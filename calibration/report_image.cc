#include "calibration/report_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace anthesis::calibration {

namespace {

const cv::Scalar kBackground(250, 250, 250);
const cv::Scalar kInk(40, 40, 40);
const cv::Scalar kGrid(215, 215, 215);
const cv::Scalar kBar(200, 130, 40);
const cv::Scalar kBad(40, 40, 220);
constexpr int kPanel = 420;  // panel width
constexpr int kPanelHeight = 330;

std::string Fmt(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

void Text(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.45, const cv::Scalar& colour = kInk,
          int thickness = 1) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thickness, cv::LINE_AA);
}

// Colour bar with its scale, at the right edge of a panel.
void ColourBar(cv::Mat& panel, double max_value, const std::string& unit) {
  const cv::Rect bar(panel.cols - 46, 40, 14, panel.rows - 80);
  cv::Mat ramp(bar.height, 1, CV_8U);
  for (int r = 0; r < bar.height; ++r) ramp.at<uchar>(r) = static_cast<uchar>(255 - 255 * r / std::max(1, bar.height - 1));
  cv::Mat colours;
  cv::applyColorMap(ramp, colours, cv::COLORMAP_TURBO);
  cv::resize(colours, colours, bar.size(), 0, 0, cv::INTER_NEAREST);
  colours.copyTo(panel(bar));
  Text(panel, Fmt("%.2f", max_value), {bar.x - 8, bar.y - 6}, 0.38);
  Text(panel, "0 " + unit, {bar.x - 8, bar.y + bar.height + 14}, 0.38);
}

cv::Mat NewPanel(const std::string& title) {
  cv::Mat panel(kPanelHeight, kPanel, CV_8UC3, kBackground);
  Text(panel, title, {10, 20}, 0.5, kInk, 1);
  return panel;
}

// Per-view RMS bars, worst first; outlier counts in red above the bars.
cv::Mat ErrorBars(const CameraReport& report) {
  cv::Mat panel = NewPanel("Per-view RMS (px), worst first");
  const std::vector<const ViewResidual*> views = WorstViewsFirst(report.calibration);
  if (views.empty()) return panel;
  const cv::Rect plot(46, 40, kPanel - 60, kPanelHeight - 120);
  const double top = std::max(1e-6, views.front()->rms_px * 1.15);
  for (int i = 0; i <= 4; ++i) {
    const int y = plot.y + plot.height - plot.height * i / 4;
    cv::line(panel, {plot.x, y}, {plot.x + plot.width, y}, kGrid);
    Text(panel, Fmt("%.2f", top * i / 4), {4, y + 4}, 0.35);
  }
  const double width = static_cast<double>(plot.width) / views.size();
  for (size_t i = 0; i < views.size(); ++i) {
    const int h = static_cast<int>(plot.height * views[i]->rms_px / top);
    const int x0 = plot.x + static_cast<int>(i * width + 1);
    const int x1 = plot.x + static_cast<int>((i + 1) * width - 1);
    cv::rectangle(panel, {x0, plot.y + plot.height - h}, {std::max(x0, x1), plot.y + plot.height}, kBar, cv::FILLED);
    const int outliers = views[i]->corner_count - views[i]->inlier_count;
    if (outliers > 0) Text(panel, std::to_string(outliers), {x0, plot.y + plot.height - h - 4}, 0.32, kBad);
    if (views.size() <= 30) {
      // Rotated labels would need a warp; a short name under each bar does.
      std::string name = views[i]->name;
      const size_t slash = name.find_last_of('/');
      if (slash != std::string::npos) name = name.substr(slash + 1);
      const size_t dot = name.find_last_of('.');
      if (dot != std::string::npos && dot > 0) name = name.substr(0, dot);  // "left07", not "ft07.jpg"
      if (name.size() > 8) name = name.substr(name.size() - 8);
      cv::Mat label(14, 70, CV_8UC3, kBackground);
      Text(label, name, {1, 11}, 0.33);
      cv::Mat rotated;
      cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
      const int lx = std::min(panel.cols - rotated.cols, std::max(0, (x0 + x1) / 2 - 7));
      const int ly = plot.y + plot.height + 4;
      const int lh = std::min(rotated.rows, panel.rows - ly);
      if (lh > 0) rotated(cv::Rect(0, 0, rotated.cols, lh)).copyTo(panel(cv::Rect(lx, ly, rotated.cols, lh)));
    }
  }
  const double rms = report.calibration.rms_px;
  const int y = plot.y + plot.height - static_cast<int>(plot.height * rms / top);
  cv::line(panel, {plot.x, y}, {plot.x + plot.width, y}, kBad, 1, cv::LINE_AA);
  Text(panel, "all " + Fmt("%.3f", rms), {plot.x + plot.width - 70, y - 4}, 0.38, kBad);
  return panel;
}

// Corners of every used view over the image, coloured by density; outliers in red.
cv::Mat CoveragePanel(const CameraReport& report, const std::vector<BoardObservation>& views) {
  cv::Mat panel = NewPanel("Coverage: corners seen");
  const CameraModel& camera = report.calibration.camera;
  const double scale = std::min((kPanel - 70.0) / camera.width, (kPanelHeight - 60.0) / camera.height);
  const cv::Size area(static_cast<int>(camera.width * scale), static_cast<int>(camera.height * scale));
  const cv::Rect frame(10, 36, area.width, area.height);
  cv::Mat heat = cv::Mat::zeros(12, 16, CV_32F);
  for (const ViewResidual& v : report.calibration.views) {
    for (const Eigen::Vector2d& p : views[static_cast<size_t>(v.input_index)].corners_px) {
      const int c = std::clamp(static_cast<int>((p.x() + 0.5) / camera.width * heat.cols), 0, heat.cols - 1);
      const int r = std::clamp(static_cast<int>((p.y() + 0.5) / camera.height * heat.rows), 0, heat.rows - 1);
      heat.at<float>(r, c) += 1.0f;
    }
  }
  double max_count = 0;
  cv::minMaxLoc(heat, nullptr, &max_count);
  ColourMap(heat, area, max_count).copyTo(panel(frame));
  for (const ViewResidual& v : report.calibration.views) {
    const BoardObservation& obs = views[static_cast<size_t>(v.input_index)];
    for (size_t c = 0; c < obs.corners_px.size(); ++c) {
      const cv::Point at(frame.x + static_cast<int>(obs.corners_px[c].x() * scale), frame.y + static_cast<int>(obs.corners_px[c].y() * scale));
      if (v.inlier[c]) {
        cv::circle(panel, at, 1, cv::Scalar(255, 255, 255), cv::FILLED);
      } else {
        cv::drawMarker(panel, at, kBad, cv::MARKER_CROSS, 7, 2);
      }
    }
  }
  cv::rectangle(panel, frame, kInk);
  ColourBar(panel, max_count, "");
  Text(panel, std::to_string(report.calibration.views.size()) + " views, " + std::to_string(report.calibration.corners_rejected) +
                  " outlier corners (x)",
       {10, kPanelHeight - 10}, 0.4);
  return panel;
}

// Every corner's residual vector as a point; the circle is 3 sigma.
cv::Mat ResidualPanel(const CameraReport& report) {
  cv::Mat panel = NewPanel("Residuals (px)");
  const MonoCalibration& c = report.calibration;
  double extent = 3.5 * std::max(1e-3, c.residual_sigma_px);
  for (const ViewResidual& v : c.views) {
    for (size_t i = 0; i < v.residuals_px.size(); ++i) {
      if (!v.inlier[i] && v.residuals_px[i].allFinite()) extent = std::max(extent, 1.1 * v.residuals_px[i].cwiseAbs().maxCoeff());
    }
  }
  extent = std::min(extent, 50.0);
  const cv::Point centre(kPanel / 2 - 20, kPanelHeight / 2 + 10);
  const double scale = (kPanelHeight / 2.0 - 30) / extent;
  cv::line(panel, {centre.x - kPanelHeight / 2 + 30, centre.y}, {centre.x + kPanelHeight / 2 - 30, centre.y}, kGrid);
  cv::line(panel, {centre.x, centre.y - kPanelHeight / 2 + 30}, {centre.x, centre.y + kPanelHeight / 2 - 30}, kGrid);
  for (const ViewResidual& v : c.views) {
    for (size_t i = 0; i < v.residuals_px.size(); ++i) {
      const Eigen::Vector2d r = v.residuals_px[i];
      if (!r.allFinite()) continue;
      const cv::Point at(centre.x + static_cast<int>(std::clamp(r.x(), -extent, extent) * scale),
                         centre.y + static_cast<int>(std::clamp(r.y(), -extent, extent) * scale));
      cv::circle(panel, at, v.inlier[i] ? 1 : 2, v.inlier[i] ? kBar : kBad, cv::FILLED);
    }
  }
  cv::circle(panel, centre, static_cast<int>(3 * c.residual_sigma_px * scale), kInk, 1, cv::LINE_AA);
  Text(panel, "+-" + Fmt("%.2f", extent) + " px, circle 3 sigma = " + Fmt("%.2f", 3 * c.residual_sigma_px), {10, kPanelHeight - 10}, 0.4);
  return panel;
}

cv::Mat UncertaintyPanel(const CameraReport& report) {
  if (!report.uncertainty) {
    cv::Mat panel = NewPanel("Projection uncertainty");
    Text(panel, "not available", {20, kPanelHeight / 2});
    return panel;
  }
  const UncertaintyMap& map = *report.uncertainty;
  cv::Mat panel = NewPanel("Projection uncertainty at " + Fmt("%.0f", map.working_distance) + " (px, 1 sigma)");
  const CameraModel& camera = report.calibration.camera;
  const double scale = std::min((kPanel - 70.0) / camera.width, (kPanelHeight - 60.0) / camera.height);
  const cv::Size area(static_cast<int>(camera.width * scale), static_cast<int>(camera.height * scale));
  const cv::Rect frame(10, 36, area.width, area.height);
  cv::Mat smooth;
  cv::resize(map.std_px, smooth, area, 0, 0, cv::INTER_LINEAR);
  ColourMap(smooth, area, map.max_px).copyTo(panel(frame));
  cv::rectangle(panel, frame, kInk);
  ColourBar(panel, map.max_px, "px");
  Text(panel, "centre " + Fmt("%.3f", map.centre_px) + ", mean " + Fmt("%.3f", map.mean_px) + ", max " + Fmt("%.3f", map.max_px),
       {10, kPanelHeight - 10}, 0.4);
  return panel;
}

std::string Summary(const std::string& name, const CameraReport& report) {
  const MonoCalibration& c = report.calibration;
  std::string line = name + ": " + LensModelName(c.camera.lens) + "  fx " + Fmt("%.2f", c.camera.fx) + " +- " +
                     Fmt("%.2f", c.StdDev("fx")) + "  fy " + Fmt("%.2f", c.camera.fy) + "  cx " + Fmt("%.2f", c.camera.cx) +
                     " +- " + Fmt("%.2f", c.StdDev("cx")) + "  cy " + Fmt("%.2f", c.camera.cy) + " +- " +
                     Fmt("%.2f", c.StdDev("cy")) + "   RMS " + Fmt("%.3f", c.rms_px) + " px";
  if (report.cross_validation) line += "  held-out " + Fmt("%.3f", report.cross_validation->heldout_rms_px) + " px";
  if (report.opencv) line += "  (plain OpenCV " + Fmt("%.3f", report.opencv->rms_px) + " / " + Fmt("%.3f", report.opencv->heldout_rms_px) + ")";
  return line;
}

}  // namespace

cv::Mat ColourMap(const cv::Mat& values, cv::Size size, double max_value) {
  cv::Mat v;
  values.convertTo(v, CV_64F);
  if (max_value <= 0) cv::minMaxLoc(v, nullptr, &max_value);
  if (max_value <= 0) max_value = 1.0;
  cv::Mat scaled;
  v.convertTo(scaled, CV_8U, 255.0 / max_value);
  cv::Mat colours;
  cv::applyColorMap(scaled, colours, cv::COLORMAP_TURBO);
  if (colours.size() != size) cv::resize(colours, colours, size, 0, 0, cv::INTER_NEAREST);
  return colours;
}

Expected<cv::Mat> RenderReportImage(const CalibrationReport& report, const std::vector<BoardObservation>& left_views,
                                    const std::vector<BoardObservation>& right_views, const std::string& title) {
  const auto check = [](const CameraReport& r, const std::vector<BoardObservation>& views) -> Status {
    for (const ViewResidual& v : r.calibration.views) {
      if (v.input_index < 0 || v.input_index >= static_cast<int>(views.size())) {
        return MakeError(ErrorCode::kInvalidArgument, "the report does not belong to these views");
      }
    }
    return Status::Ok();
  };
  ANTHESIS_RETURN_IF_ERROR(check(report.left, left_views));
  if (report.right) ANTHESIS_RETURN_IF_ERROR(check(*report.right, right_views));
  try {
    std::vector<cv::Mat> rows;
    std::vector<std::string> lines = {title};
    const auto row = [&](const std::string& name, const CameraReport& r, const std::vector<BoardObservation>& views) {
      cv::Mat out;
      cv::hconcat(std::vector<cv::Mat>{ErrorBars(r), CoveragePanel(r, views), ResidualPanel(r), UncertaintyPanel(r)}, out);
      rows.push_back(out);
      lines.push_back(Summary(name, r));
    };
    row(report.right ? "left" : "camera", report.left, left_views);
    if (report.right) row("right", *report.right, right_views);
    if (report.stereo) {
      const StereoCalibration& s = *report.stereo;
      lines.push_back("stereo: baseline " + Fmt("%.3f", s.pose[6].value) + " +- " + Fmt("%.3f", s.pose[6].std_dev) +
                      "  joint RMS " + Fmt("%.3f", s.rms_px) + " px  rectified epipolar error median " +
                      Fmt("%.3f", s.epipolar.median_px) + " px, 95% " + Fmt("%.3f", s.epipolar.p95_px) + " px");
    }
    const int header = 14 + 22 * static_cast<int>(lines.size());
    cv::Mat head(header, rows.front().cols, CV_8UC3, cv::Scalar(255, 255, 255));
    for (size_t i = 0; i < lines.size(); ++i) {
      Text(head, lines[i], {12, 24 + 22 * static_cast<int>(i)}, i == 0 ? 0.65 : 0.5, kInk, i == 0 ? 2 : 1);
    }
    rows.insert(rows.begin(), head);
    cv::Mat out;
    cv::vconcat(rows, out);
    return out;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("drawing the report failed: ") + e.what());
  }
}

}  // namespace anthesis::calibration
