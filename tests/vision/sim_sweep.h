// Renders a run of simulated scenes and scores the 2D vision on them (shared by the floor
// tests and the slow sweep).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "calibration/base/timing.h"
#include "gui/cli/vision_eval.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"

namespace anthesis::cli::testing {

struct Sweep {
  std::map<std::string, double> f1;  // mean per scene, by method
  int targets = 0;
  int matched_targets = 0;
  int detections = 0;
  int matched_detections = 0;
  std::vector<double> orientation_errors;        // the detector's (growth axis fused with A -> B)
  std::vector<double> paper_orientation_errors;  // paper C's A -> ellipse centre
  std::vector<double> axis_3d_errors;            // monocular 3D growth axis vs truth, deg
  std::vector<double> pistil_errors;
  std::vector<double> stamen_errors;
};

inline double ShareWithin(const std::vector<double>& v, double limit) {
  if (v.empty()) return 0.0;
  int n = 0;
  for (double x : v) n += x <= limit ? 1 : 0;
  return static_cast<double>(n) / v.size();
}

inline Sweep RunSweep(vision::Species species, uint64_t first_seed, int scenes) {
  Sweep out;
  const auto options = robot::sim::SceneOptions::ForSpecies(species);
  auto renderer = robot::sim::SceneRenderer::Create(options.camera);
  EXPECT_TRUE(renderer.ok());
  VisionEvalOptions eval_options;
  eval_options.species = species;
  if (species == vision::Species::kChrysanthemum) eval_options.methods.push_back(vision::SegmentationMethod::kFcm);
  std::map<std::string, std::vector<double>> f1;
  for (int i = 0; i < scenes; ++i) {
    auto world = robot::sim::GenerateWorld(options, first_seed + i);
    EXPECT_TRUE(world.ok());
    auto view = renderer->Render(*world, world->framing_camera_from_world);
    EXPECT_TRUE(view.ok());
    auto eval = EvaluateView(*view, eval_options);
    EXPECT_TRUE(eval.ok()) << eval.error().message;
    for (const auto& [method, s] : eval->segmentation) f1[method].push_back(s.f1);
    out.targets += eval->targets;
    out.matched_targets += eval->matched_targets;
    out.detections += eval->detections;
    out.matched_detections += eval->matched_detections;
    for (const auto& f : eval->flowers) {
      if (std::isfinite(f.orientation_error_deg)) out.orientation_errors.push_back(f.orientation_error_deg);
      if (std::isfinite(f.paper_orientation_error_deg)) {
        out.paper_orientation_errors.push_back(f.paper_orientation_error_deg);
      }
      if (std::isfinite(f.axis_in_camera_error_deg)) out.axis_3d_errors.push_back(f.axis_in_camera_error_deg);
      if (std::isfinite(f.pistil_error_px)) out.pistil_errors.push_back(f.pistil_error_px);
      if (std::isfinite(f.stamen_error_px)) out.stamen_errors.push_back(f.stamen_error_px);
    }
  }
  for (const auto& [method, v] : f1) out.f1[method] = Mean(v);
  std::printf("%d scenes from seed %llu:", scenes, static_cast<unsigned long long>(first_seed));
  for (const auto& [method, v] : out.f1) std::printf(" %s F1 %.4f", method.c_str(), v);
  std::printf(" | recall %d/%d precision %d/%d | pistil median %.2f px, stamen median %.2f px\n",
              out.matched_targets, out.targets, out.matched_detections, out.detections,
              out.pistil_errors.empty() ? NAN : Median(out.pistil_errors),
              out.stamen_errors.empty() ? NAN : Median(out.stamen_errors));
  std::printf("  orientation within 5 deg %.3f (median %.2f), paper C %.3f (median %.2f), 3D axis median %.2f deg\n",
              ShareWithin(out.orientation_errors, 5.0),
              out.orientation_errors.empty() ? NAN : Median(out.orientation_errors),
              ShareWithin(out.paper_orientation_errors, 5.0),
              out.paper_orientation_errors.empty() ? NAN : Median(out.paper_orientation_errors),
              out.axis_3d_errors.empty() ? NAN : Median(out.axis_3d_errors));
  return out;
}


}  // namespace anthesis::cli::testing
