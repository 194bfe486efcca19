#include "gui/cli/opencv_stereo.h"

#include <limits>

#include <opencv2/imgproc.hpp>

namespace anthesis::cli {

const char* SgbmModeName(int mode) {
  switch (mode) {
    case cv::StereoSGBM::MODE_SGBM: return "sgbm";
    case cv::StereoSGBM::MODE_HH: return "hh";
    case cv::StereoSGBM::MODE_SGBM_3WAY: return "sgbm_3way";
    case cv::StereoSGBM::MODE_HH4: return "hh4";
  }
  return "unknown";
}

nlohmann::json ToJson(const BmParams& p) {
  return {{"block_size", p.block_size},           {"prefilter_cap", p.prefilter_cap},
          {"texture_threshold", p.texture_threshold}, {"uniqueness_ratio", p.uniqueness_ratio},
          {"speckle_window", p.speckle_window},   {"speckle_range", p.speckle_range},
          {"disp12_max_diff", p.disp12_max_diff}};
}

nlohmann::json ToJson(const SgbmParams& p) {
  return {{"block_size", p.block_size},         {"p1_factor", p.p1_factor},
          {"p2_factor", p.p2_factor},           {"prefilter_cap", p.prefilter_cap},
          {"uniqueness_ratio", p.uniqueness_ratio}, {"speckle_window", p.speckle_window},
          {"speckle_range", p.speckle_range},   {"disp12_max_diff", p.disp12_max_diff},
          {"mode", SgbmModeName(p.mode)},       {"colour", p.colour}};
}

OpenCvStereo OpenCvStereo::Bm(const BmParams& p, int num_disparities) {
  OpenCvStereo s;
  auto bm = cv::StereoBM::create(num_disparities, p.block_size);
  bm->setPreFilterCap(p.prefilter_cap);
  bm->setTextureThreshold(p.texture_threshold);
  bm->setUniquenessRatio(p.uniqueness_ratio);
  bm->setSpeckleWindowSize(p.speckle_window);
  bm->setSpeckleRange(p.speckle_range);
  bm->setDisp12MaxDiff(p.disp12_max_diff);
  s.matcher_ = bm;
  return s;
}

OpenCvStereo OpenCvStereo::Sgbm(const SgbmParams& p, int num_disparities) {
  OpenCvStereo s;
  const int channels = p.colour ? 3 : 1;
  const int area = p.block_size * p.block_size;
  s.matcher_ = cv::StereoSGBM::create(0, num_disparities, p.block_size, p.p1_factor * channels * area,
                                      p.p2_factor * channels * area, p.disp12_max_diff, p.prefilter_cap,
                                      p.uniqueness_ratio, p.speckle_window, p.speckle_range, p.mode);
  s.colour_ = p.colour;
  return s;
}

cv::Mat OpenCvStereo::Prepare(const cv::Mat& bgr) const {
  if (colour_ || bgr.channels() == 1) return bgr;
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

Expected<cv::Mat> OpenCvStereo::ComputePrepared(const cv::Mat& left, const cv::Mat& right) {
  cv::Mat fixed;
  try {
    matcher_->compute(left, right, fixed);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("OpenCV stereo failed: ") + e.what());
  }
  // CV_16S with 4 fractional bits; (minDisparity - 1) * 16 marks invalid pixels.
  cv::Mat out(fixed.size(), CV_32FC1);
  const float inf = std::numeric_limits<float>::infinity();
  for (int y = 0; y < fixed.rows; ++y) {
    const int16_t* f = fixed.ptr<int16_t>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < fixed.cols; ++x) o[x] = f[x] < 0 ? inf : static_cast<float>(f[x]) / 16.0f;
  }
  return out;
}

Expected<cv::Mat> OpenCvStereo::Compute(const cv::Mat& left_bgr, const cv::Mat& right_bgr) {
  return ComputePrepared(Prepare(left_bgr), Prepare(right_bgr));
}

std::vector<BmParams> BmTuningGrid() {
  std::vector<BmParams> grid;
  for (int block : {5, 7, 9, 11, 13, 15, 17, 21}) {
    for (int texture : {0, 10}) {
      for (int uniqueness : {0, 5, 15}) {
        for (int speckle : {0, 100}) {
          for (int disp12 : {-1, 1}) {
            BmParams p;
            p.block_size = block;
            p.texture_threshold = texture;
            p.uniqueness_ratio = uniqueness;
            p.speckle_window = speckle;
            p.disp12_max_diff = disp12;
            grid.push_back(p);
          }
        }
      }
    }
  }
  return grid;
}

std::vector<SgbmParams> SgbmTuningGrid() {
  std::vector<SgbmParams> grid;
  for (int block : {1, 3, 5, 7, 9}) {
    for (auto [f1, f2] : {std::pair{4, 16}, std::pair{8, 32}, std::pair{8, 64}, std::pair{16, 64}}) {
      for (int uniqueness : {0, 5, 10}) {
        for (int speckle : {0, 100}) {
          for (int disp12 : {-1, 1}) {
            for (bool colour : {false, true}) {
              SgbmParams p;
              p.block_size = block;
              p.p1_factor = f1;
              p.p2_factor = f2;
              p.uniqueness_ratio = uniqueness;
              p.speckle_window = speckle;
              p.disp12_max_diff = disp12;
              p.colour = colour;
              grid.push_back(p);
            }
          }
        }
      }
    }
  }
  return grid;
}

}  // namespace anthesis::cli
