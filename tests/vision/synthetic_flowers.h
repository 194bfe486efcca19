// Small synthetic test images with known geometry: flowers drawn as filled ellipses with a
// darker pistil or a yellow stamen disc at a known offset, on a noisy leaf-green background.
#pragma once

#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace anthesis::vision::testing {

struct SyntheticFlower {
  cv::Point2d centre;          // petal ellipse centre B, px
  double semi_major = 30.0;    // px
  double semi_minor = 22.0;    // px
  double angle_deg = 0.0;      // major axis image angle
  cv::Point2d pistil_offset;   // A - B, px
  double pistil_radius = 4.0;  // px
};

inline cv::Scalar kLeafGreen() { return {40, 120, 60}; }
// Paper H's scenes: three saturation peaks (white petals, dull foliage, yellow stamens).
inline cv::Scalar kDullFoliage() { return {70, 105, 80}; }
inline cv::Scalar kPetalYellow() { return {40, 200, 235}; }
inline cv::Scalar kPistilDark() { return {30, 110, 140}; }
inline cv::Scalar kPetalWhite() { return {235, 240, 240}; }
inline cv::Scalar kStamenYellow() { return {20, 190, 235}; }

// Subpixel drawing with cv's shift parameter.
inline void FillEllipse(cv::Mat& img, cv::Point2d c, double a, double b, double angle, const cv::Scalar& colour) {
  constexpr int kShift = 4;
  const double s = 1 << kShift;
  cv::ellipse(img, cv::Point(static_cast<int>(std::lround(c.x * s)), static_cast<int>(std::lround(c.y * s))),
              cv::Size(static_cast<int>(std::lround(a * s)), static_cast<int>(std::lround(b * s))), angle, 0, 360,
              colour, cv::FILLED, cv::LINE_8, kShift);
}

// Draws flowers on a green background with mild noise. truth (optional) gets 255 on flower pixels.
inline cv::Mat DrawScene(cv::Size size, const std::vector<SyntheticFlower>& flowers, bool chrysanthemum,
                         cv::Mat* truth = nullptr, unsigned seed = 7) {
  cv::Mat img(size, CV_8UC3, chrysanthemum ? kDullFoliage() : kLeafGreen());
  cv::Mat t = cv::Mat::zeros(size, CV_8UC1);
  for (const auto& f : flowers) {
    FillEllipse(img, f.centre, f.semi_major, f.semi_minor, f.angle_deg, chrysanthemum ? kPetalWhite() : kPetalYellow());
    FillEllipse(t, f.centre, f.semi_major, f.semi_minor, f.angle_deg, cv::Scalar(255));
    const cv::Point2d a = f.centre + f.pistil_offset;
    FillEllipse(img, a, f.pistil_radius, f.pistil_radius, 0, chrysanthemum ? kStamenYellow() : kPistilDark());
  }
  cv::Mat noise(size, CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat img16;
  img.convertTo(img16, CV_16SC3);
  img16 += noise;
  img16.convertTo(img, CV_8UC3);
  if (truth != nullptr) *truth = t;
  return img;
}

}  // namespace anthesis::vision::testing
