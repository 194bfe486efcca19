// PFM (Portable Float Map) files, the format of Middlebury's disparity maps: "Pf" (one
// channel) or "PF" (three), width and height, a scale whose sign gives the byte order
// (negative = little-endian), then float32 rows from the bottom of the image to the top.
// Middlebury marks unknown disparities as +inf; so do we.
#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::cli {

// Reads a PFM file as CV_32FC1 ("Pf") or CV_32FC3 ("PF"), top row first. Clear errors for a
// missing file, a bad header, and a file shorter than its header says.
Expected<cv::Mat> ReadPfm(const std::filesystem::path& path);

// Writes a CV_32FC1 or CV_32FC3 image as little-endian PFM (scale -1).
Status WritePfm(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace anthesis::cli
