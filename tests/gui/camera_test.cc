// The Camera panel off-screen on the simulated rig: overlay pixels where the flowers are, layer
// toggles, selection highlight; plus the click-to-select rule on a known outline (in-process).
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/gui/gui_test_support.h"

namespace anthesis::testing {
namespace {

// A flower's bbox (image px) in screen pixels, through the dump's image rect and scale.
cv::Rect ScreenBox(const nlohmann::json& dump, const nlohmann::json& flower) {
  const auto& rect = dump["ui"]["camera"]["image_rect"];
  const double scale = dump["ui"]["camera"]["image_scale"].get<double>();
  const auto& b = flower["bbox"];
  const double x = rect[0].get<double>() + b[0].get<double>() * scale;
  const double y = rect[1].get<double>() + b[1].get<double>() * scale;
  return cv::Rect(static_cast<int>(x), static_cast<int>(y), static_cast<int>(b[2].get<double>() * scale + 1),
                  static_cast<int>(b[3].get<double>() * scale + 1));
}

TEST(GuiCamera, OverlayIsDrawnWhereTheFlowersAreAndTogglesOff) {
  ANTHESIS_REQUIRE_XVFB();
  const StationRun run = RunOffscreen(GuiScript("camera.script"), "camera");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto on = ReadJson(run.out_dir / "overlay_on.json");
  const auto off = ReadJson(run.out_dir / "overlay_off.json");
  ASSERT_GE(on["camera"]["flowers"].size(), 2u);
  EXPECT_EQ(on["camera"]["frame_sequence"], off["camera"]["frame_sequence"]) << "the frame was frozen";
  EXPECT_EQ(on["camera"]["width"], 640);
  EXPECT_NE(on["camera"]["description"].get<std::string>().find("simulated camera"), std::string::npos);

  const cv::Mat png_on = ReadPng(run.out_dir / "overlay_on.png");
  const cv::Mat png_off = ReadPng(run.out_dir / "overlay_off.png");
  const auto& rect = on["ui"]["camera"]["image_rect"];
  const cv::Rect image(static_cast<int>(rect[0].get<double>()), static_cast<int>(rect[1].get<double>()),
                       static_cast<int>(rect[2].get<double>()), static_cast<int>(rect[3].get<double>()));
  ASSERT_GT(image.area(), 100 * 100);
  // Which screen pixels the overlay changed.
  cv::Mat diff;
  cv::absdiff(png_on, png_off, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  const cv::Mat changed = cv::max(cv::max(channels[0], channels[1]), channels[2]) > 25;
  cv::Mat flower_zone = cv::Mat::zeros(changed.size(), CV_8UC1);
  for (const auto& flower : on["camera"]["flowers"]) {
    cv::Rect box = ScreenBox(on, flower);
    cv::rectangle(flower_zone, box, 255, cv::FILLED);
    // Inside each flower, the tint and outlines changed a good share of the pixels.
    box &= image;
    const double share = static_cast<double>(cv::countNonZero(changed(box))) / box.area();
    EXPECT_GT(share, 0.2) << "flower " << flower["id"] << " has no overlay on screen";
  }
  // Arrows and ellipses may reach a little beyond a bbox; far from every flower nothing changed.
  cv::dilate(flower_zone, flower_zone, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(41, 41)));
  cv::Mat outside = cv::Mat::zeros(changed.size(), CV_8UC1);
  outside(image).setTo(255);
  outside.setTo(0, flower_zone);
  const double outside_share = static_cast<double>(cv::countNonZero(changed & outside)) /
                               std::max(1, cv::countNonZero(outside));
  EXPECT_LT(outside_share, 0.02) << "the overlay changed pixels far from every flower";

  // The selected flower is outlined in yellow, in the camera view.
  const auto selected = ReadJson(run.out_dir / "selected.json");
  EXPECT_EQ(selected["selection"]["flower_id"], 1);
  const cv::Mat png_selected = ReadPng(run.out_dir / "selected.png");
  nlohmann::json flower1;
  for (const auto& f : selected["camera"]["flowers"]) {
    if (f["id"] == 1) flower1 = f;
  }
  ASSERT_FALSE(flower1.is_null());
  cv::Rect ring = ScreenBox(selected, flower1);
  ring.x -= 5;
  ring.y -= 5;
  ring.width += 10;
  ring.height += 10;
  ring &= cv::Rect(0, 0, png_selected.cols, png_selected.rows);
  cv::Mat split_sel[3];
  cv::split(png_selected(ring), split_sel);
  const cv::Mat yellow = (split_sel[2] > 200) & (split_sel[1] > 170) & (split_sel[0] < 90);
  EXPECT_GT(cv::countNonZero(yellow), ring.width) << "no yellow selection outline around flower 1";

  const auto summary = ReadJson(run.out_dir / "summary.json");
  EXPECT_TRUE(summary["ok"].get<bool>());
}

}  // namespace
}  // namespace anthesis::testing
