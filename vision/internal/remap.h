// Bilinear remap of 8-bit BGR images with OpenCV's fixed-point maps, bit for bit as
// cv::remap(src, dst, map_xy, map_fraction, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0) computes
// it (the rectification's remap was 65 instructions a pixel inside OpenCV 4.6; here the pixels
// whose 2x2 neighbours are inside go eight at a time with AVX2 gathers).
#pragma once

#include <opencv2/core.hpp>

namespace anthesis::vision::internal {

// src CV_8UC3; map_xy CV_16SC2 (integer source x, y) and map_fraction CV_16UC1 (y * 32 + x
// of the 1/32 px fraction) as cv::convertMaps makes them; dst CV_8UC3 of the maps' size (may
// be a view into a larger image; only its pixels are written). `vector`: false runs the
// portable loop only (for tests; the AVX2 path is compiled where the target has AVX2).
void RemapLinearBgr(const cv::Mat& src, const cv::Mat& map_xy, const cv::Mat& map_fraction, cv::Mat& dst,
                    bool vector = true);

}  // namespace anthesis::vision::internal
