// OpenCV's StereoBM and StereoSGBM as benchmark peers, with their parameters spelled out,
// outputs converted to our convention (CV_32FC1 px, +inf = invalid), and a grid of
// parameter values to tune them on a data set before comparing (so the comparison is fair).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>

#include "calibration/base/expected.h"

namespace anthesis::cli {

struct BmParams {
  int block_size = 15;         // odd, 5..255
  int prefilter_cap = 31;
  int texture_threshold = 10;
  int uniqueness_ratio = 15;   // percent
  int speckle_window = 100;    // 0 = no speckle filter
  int speckle_range = 32;
  int disp12_max_diff = 1;     // -1 = no left-right check
};

struct SgbmParams {
  int block_size = 5;          // odd
  int p1_factor = 8;           // P1 = p1_factor * channels * block_size^2 (OpenCV's advice: 8)
  int p2_factor = 32;          // P2 = p2_factor * channels * block_size^2 (OpenCV's advice: 32)
  int prefilter_cap = 63;
  int uniqueness_ratio = 10;   // percent
  int speckle_window = 100;    // 0 = no speckle filter
  int speckle_range = 2;
  int disp12_max_diff = 1;     // -1 = no left-right check
  int mode = cv::StereoSGBM::MODE_SGBM;  // MODE_SGBM (5 paths), MODE_HH (8), MODE_SGBM_3WAY
  bool colour = false;         // match on BGR (true) or grey
};

const char* SgbmModeName(int mode);  // "sgbm", "hh", "sgbm_3way", "hh4"
nlohmann::json ToJson(const BmParams& p);
nlohmann::json ToJson(const SgbmParams& p);

// numDisparities is the search range (a multiple of 16), disparities 0 .. n-1.
class OpenCvStereo {
 public:
  static OpenCvStereo Bm(const BmParams& params, int num_disparities);
  static OpenCvStereo Sgbm(const SgbmParams& params, int num_disparities);

  // left/right: CV_8UC3 BGR (converted as the method needs); returns CV_32FC1 px, +inf invalid.
  Expected<cv::Mat> Compute(const cv::Mat& left_bgr, const cv::Mat& right_bgr);
  // The same from prepared inputs (grey, or BGR when the method matches on colour), so timing
  // measures the matcher only.
  Expected<cv::Mat> ComputePrepared(const cv::Mat& left, const cv::Mat& right);
  // Converts BGR input into what ComputePrepared expects.
  cv::Mat Prepare(const cv::Mat& bgr) const;

 private:
  cv::Ptr<cv::StereoMatcher> matcher_;
  bool colour_ = false;
};

// Candidate parameter sets for tuning (a grid around OpenCV's documented advice).
std::vector<BmParams> BmTuningGrid();
std::vector<SgbmParams> SgbmTuningGrid();

}  // namespace anthesis::cli
