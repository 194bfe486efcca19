#include "robot/sim/internal/post_process.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "robot/sim/internal/parallel.h"
#include "robot/sim/internal/sim_math.h"

namespace anthesis::robot::sim::internal {
namespace {

// Blackbody colour in linear RGB (approximation of the CIE locus, fitted curves), normalised
// so that its green channel is 1.
std::array<double, 3> KelvinRgb(double kelvin) {
  const double t = std::clamp(kelvin, 1500.0, 15000.0) / 100.0;
  double r, g, b;
  if (t <= 66) {
    r = 255;
    g = 99.4708025861 * std::log(t) - 161.1195681661;
    b = t <= 19 ? 0 : 138.5177312231 * std::log(t - 10) - 305.0447927307;
  } else {
    r = 329.698727446 * std::pow(t - 60, -0.1332047592);
    g = 288.1221695283 * std::pow(t - 60, -0.0755148492);
    b = 255;
  }
  auto lin = [](double v) { return std::pow(std::clamp(v, 1.0, 255.0) / 255.0, 2.2); };
  const double gl = lin(g);
  return {lin(r) / gl, 1.0, lin(b) / gl};
}

// Three approximately Gaussian values (each a sum of three 7-bit uniforms: Irwin-Hall, zero
// mean, unit variance) from one 64-bit hash.
inline void HashGauss3(uint64_t h, float out[3]) {
  for (int i = 0; i < 3; ++i) {
    const uint64_t bits = h >> (21 * i);
    const float sum = static_cast<float>((bits & 127) + ((bits >> 7) & 127) + ((bits >> 14) & 127));
    // Each uniform in [0, 127]: mean 63.5, variance (128^2 - 1) / 12.
    out[i] = (sum - 190.5f) * (1.f / 63.99f);
  }
}

// The sRGB transfer curve as a table over [0, 1] linear (65536 steps: finer than one output
// level even in the darkest tones).
class SrgbCurve {
 public:
  SrgbCurve() : table_(kSize), shot_(kSize) {
    auto level = [](double v) {
      return 255.0 * (v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055);
    };
    for (int i = 0; i < kSize; ++i) {
      const double v = static_cast<double>(i) / (kSize - 1);
      table_[static_cast<size_t>(i)] = static_cast<float>(level(v));
      // Output levels per unit of shot noise: sqrt(v) * d level / dv (0 where it saturates).
      const double h = 1.0 / (kSize - 1);
      const double slope = i + 1 < kSize ? (level(v + h) - level(std::max(0.0, v - h))) / (i > 0 ? 2 * h : h) : 0.0;
      shot_[static_cast<size_t>(i)] = static_cast<float>(std::sqrt(v) * slope);
    }
  }
  // Output level (0..255, not rounded) of linear value v.
  float operator()(float v) const { return table_[Index(v)]; }
  // Spread in output levels of shot noise sigma = shot * sqrt(v), per unit `shot`.
  float ShotLevels(float v) const { return shot_[Index(v)]; }

 private:
  static constexpr int kSize = 65536;
  static size_t Index(float v) {
    return static_cast<size_t>(Clamp01(v) * static_cast<float>(kSize - 1) + 0.5f);
  }
  std::vector<float> table_;
  std::vector<float> shot_;
};

inline uint8_t Quantise(float level) {
  return static_cast<uint8_t>(std::clamp(level + 0.5f, 0.f, 255.f));
}

// Blends pre-blurred copies of the image by each pixel's circle of confusion.
cv::Mat Defocus(const cv::Mat& image, const cv::Mat& depth, const Imaging& imaging) {
  static constexpr std::array<float, 5> kSigmas = {0.f, 0.6f, 1.2f, 2.4f, 4.8f};
  std::array<cv::Mat, kSigmas.size()> levels;
  levels[0] = image;
  const auto focus = static_cast<float>(imaging.focus_distance_mm);
  const auto strength = static_cast<float>(imaging.defocus_px);
  cv::Mat sigma(image.size(), CV_32F);
  float max_sigma = 0.f;
  for (int y = 0; y < image.rows; ++y) {
    const float* z = depth.ptr<float>(y);
    float* s = sigma.ptr<float>(y);
    for (int x = 0; x < image.cols; ++x) {
      const float ratio = z[x] > 0.f ? focus / z[x] : 0.f;
      s[x] = std::min(kSigmas.back(), 2.f * strength * std::abs(1.f - ratio));
      max_sigma = std::max(max_sigma, s[x]);
    }
  }
  size_t used = 1;
  for (size_t i = 1; i < kSigmas.size(); ++i) {
    if (kSigmas[i - 1] >= max_sigma) break;
    cv::GaussianBlur(image, levels[i], cv::Size(0, 0), kSigmas[i], kSigmas[i], cv::BORDER_REFLECT);
    used = i + 1;
  }
  cv::Mat out(image.size(), image.type());
  for (int y = 0; y < image.rows; ++y) {
    const float* s = sigma.ptr<float>(y);
    auto* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < image.cols; ++x) {
      size_t i = 0;
      while (i + 2 < used && s[x] > kSigmas[i + 1]) ++i;
      if (i + 1 >= used) {
        o[x] = levels[i].at<cv::Vec3f>(y, x);
        continue;
      }
      const float w = std::clamp((s[x] - kSigmas[i]) / (kSigmas[i + 1] - kSigmas[i]), 0.f, 1.f);
      o[x] = levels[i].at<cv::Vec3f>(y, x) * (1.f - w) + levels[i + 1].at<cv::Vec3f>(y, x) * w;
    }
  }
  return out;
}

cv::Mat MotionBlur(const cv::Mat& image, double length_px, double angle_deg) {
  const int size = 2 * static_cast<int>(std::ceil(length_px / 2.0)) + 1;
  cv::Mat kernel = cv::Mat::zeros(size, size, CV_32F);
  const double a = angle_deg * CV_PI / 180.0;
  const double c = (size - 1) / 2.0;
  const int steps = 8 * size;
  for (int i = 0; i <= steps; ++i) {
    const double s = (static_cast<double>(i) / steps - 0.5) * length_px;
    const double x = c + s * std::cos(a), y = c + s * std::sin(a);
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const auto fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    auto add = [&](int xx, int yy, float w) {
      if (xx >= 0 && yy >= 0 && xx < size && yy < size) kernel.at<float>(yy, xx) += w;
    };
    add(x0, y0, (1 - fx) * (1 - fy));
    add(x0 + 1, y0, fx * (1 - fy));
    add(x0, y0 + 1, (1 - fx) * fy);
    add(x0 + 1, y0 + 1, fx * fy);
  }
  kernel /= cv::sum(kernel)[0];
  cv::Mat out;
  cv::filter2D(image, out, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
  return out;
}

}  // namespace

Rgb ColorTemperatureGains(double kelvin) {
  const auto t = KelvinRgb(kelvin), ref = KelvinRgb(5500.0);
  return {static_cast<float>(t[0] / ref[0]), 1.f, static_cast<float>(t[2] / ref[2])};
}

cv::Mat DevelopImage(const cv::Mat& linear_bgr, const cv::Mat& depth_mm, const Imaging& imaging,
                     bool effects, uint64_t noise_seed, int threads) {
  cv::Mat img = linear_bgr;
  if (effects && imaging.lens_blur_px > 0.05) {
    cv::Mat blurred;
    cv::GaussianBlur(img, blurred, cv::Size(0, 0), imaging.lens_blur_px, imaging.lens_blur_px,
                     cv::BORDER_REFLECT);
    img = blurred;
  }
  if (effects && imaging.defocus_px > 0.0) img = Defocus(img, depth_mm, imaging);
  if (effects && imaging.motion_blur_px >= 0.5) {
    img = MotionBlur(img, imaging.motion_blur_px, imaging.motion_angle_deg);
  }
  float haze = 0.f;
  cv::Vec3f haze_color(0.f, 0.f, 0.f);
  if (effects && imaging.haze > 0.0) {
    const cv::Scalar mean = cv::mean(img);
    haze = static_cast<float>(imaging.haze);
    haze_color = cv::Vec3f(static_cast<float>(mean[0]), static_cast<float>(mean[1]),
                           static_cast<float>(mean[2]));
  }
  const Rgb wb = ColorTemperatureGains(imaging.color_temperature_k);
  const auto exposure = static_cast<float>(imaging.exposure);
  const cv::Vec3f gain(wb.b * exposure, wb.g * exposure, wb.r * exposure);
  const float vignetting = effects ? static_cast<float>(imaging.vignetting) : 0.f;
  const float shot = effects ? static_cast<float>(imaging.shot_noise) : 0.f;
  const float read = effects ? static_cast<float>(imaging.read_noise_dn / 255.0) : 0.f;
  const float cx = 0.5f * static_cast<float>(img.cols - 1), cy = 0.5f * static_cast<float>(img.rows - 1);
  const float inv_r2 = 1.f / (cx * cx + cy * cy);

  static const SrgbCurve srgb;  // a constant table of a pure function, built once
  cv::Mat out(img.size(), CV_8UC3);
  ParallelFor(img.rows, threads, [&](int y, int) {
    const auto* in = img.ptr<cv::Vec3f>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    const float dy = static_cast<float>(y) - cy;
    for (int x = 0; x < img.cols; ++x) {
      const float dx = static_cast<float>(x) - cx;
      const float vig = 1.f - vignetting * (dx * dx + dy * dy) * inv_r2;
      const uint64_t pixel_key = noise_seed ^ (static_cast<uint64_t>(y) << 32 | static_cast<uint32_t>(x));
      float gauss[3] = {0.f, 0.f, 0.f};
      const bool noisy = shot > 0.f || read > 0.f;
      if (noisy) HashGauss3(SplitMix64(pixel_key), gauss);
      for (int c = 0; c < 3; ++c) {
        float v = (in[x][c] * (1.f - haze) + haze_color[c] * haze) * gain[c] * vig;
        v = std::max(v, 0.f);
        const float level = srgb(v);
        if (noisy) {
          // Shot noise (linear domain) and read noise (output levels) are independent
          // Gaussians: add one Gaussian with their combined spread in output levels.
          const float shot_levels = shot * srgb.ShotLevels(v);
          const float read_levels = read * 255.f;
          const float sigma = std::sqrt(shot_levels * shot_levels + read_levels * read_levels);
          o[x][c] = Quantise(level + sigma * gauss[c]);
        } else {
          o[x][c] = Quantise(level);
        }
      }
    }
  });
  return out;
}

}  // namespace anthesis::robot::sim::internal
