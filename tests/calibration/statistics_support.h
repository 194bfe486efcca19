// Repeated noisy trials of one synthetic scene: the reported standard deviations against the
// spread actually observed (issue 4: within a factor of 1.5). Shared by the default and the
// slow statistics tests.
#pragma once

#include <gtest/gtest.h>

#include "calibration/mono_calibration.h"
#include "calibration/synthetic_views.h"

namespace anthesis::calibration::testing {

struct Spread {
  double reported = 0.0;  // mean reported std dev
  double observed = 0.0;  // sample std dev of the estimates
};

inline std::vector<Spread> Trials(LensModel lens, int trials) {
  CameraModel truth = CameraModel::PaperC();
  truth.lens = lens;
  if (lens == LensModel::kPinhole8) truth.distortion = {0.1, -0.2, 0.001, -0.002, 0.05, 0.02, -0.01, 0.005};
  if (lens == LensModel::kFisheye) {
    truth.fx = truth.fy = 420.0;
    truth.distortion = {0.05, -0.02, 0.004, -0.001};
  }
  SyntheticViewOptions options;
  options.view_count = 20;
  options.corner_noise_px = 0.2;
  options.seed = 101;
  const auto scene = MakeSyntheticViews(truth, ChessboardSpec{9, 6, 25.0}, options);
  EXPECT_TRUE(scene.ok());
  SolveOptions solve;
  solve.lens = lens;
  std::vector<std::vector<double>> values(4);
  std::vector<Spread> spread(4);
  for (int t = 0; t < trials; ++t) {
    auto c = CalibrateMono(ResampleNoise(*scene, 0.2, 1000 + static_cast<uint64_t>(t)), solve);
    EXPECT_TRUE(c.ok());
    if (!c.ok()) continue;
    for (int i = 0; i < 4; ++i) {
      values[static_cast<size_t>(i)].push_back(c->intrinsics[static_cast<size_t>(i)].value);
      spread[static_cast<size_t>(i)].reported += c->intrinsics[static_cast<size_t>(i)].std_dev / trials;
    }
  }
  for (int i = 0; i < 4; ++i) {
    const std::vector<double>& v = values[static_cast<size_t>(i)];
    double mean = 0.0;
    for (double x : v) mean += x / static_cast<double>(v.size());
    double ss = 0.0;
    for (double x : v) ss += (x - mean) * (x - mean);
    spread[static_cast<size_t>(i)].observed = std::sqrt(ss / static_cast<double>(v.size() - 1));
  }
  return spread;
}

inline void ExpectWithinFactor(const std::vector<Spread>& spread, double factor) {
  const char* names[] = {"fx", "fy", "cx", "cy"};
  for (int i = 0; i < 4; ++i) {
    const double ratio = spread[static_cast<size_t>(i)].reported / spread[static_cast<size_t>(i)].observed;
    EXPECT_GT(ratio, 1.0 / factor) << names[i] << " reported " << spread[static_cast<size_t>(i)].reported << " observed "
                                   << spread[static_cast<size_t>(i)].observed;
    EXPECT_LT(ratio, factor) << names[i] << " reported " << spread[static_cast<size_t>(i)].reported << " observed "
                             << spread[static_cast<size_t>(i)].observed;
  }
}

}  // namespace anthesis::calibration::testing
