// `anthesis bench vision --species S --scenes N --seed K --json OUT.json [--examples E]`:
// renders N simulated scenes (seeds K .. K+N-1) and scores the 2D vision against their ground
// truth: segmentation pixel P/R/F1 per method, detection recall/precision per flower,
// orientation error distribution (share within 5 degrees, mean deviation), tilt, pistil,
// centre and stamen errors, per-stage timings (median, p95). Writes OUT.json, a Markdown report
// OUT.md and PNG plots beside it (OUT-orientation.png, OUT-pistil.png, OUT-segmentation.png,
// OUT-examples.png).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "calibration/base/timing.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/plots.h"
#include "gui/cli/vision_eval.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"

namespace anthesis::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct BenchVisionArgs {
  std::string species = "cantaloupe";
  int scenes = 100;
  uint64_t seed = 1;
  std::string json_out;
  int examples = 6;
  bool no_pixel_fcm = false;
};

std::vector<double> Finite(const std::vector<double>& v) {
  std::vector<double> out;
  for (double x : v) {
    if (std::isfinite(x)) out.push_back(x);
  }
  return out;
}

json Distribution(const std::vector<double>& values) {
  const auto v = Finite(values);
  if (v.empty()) return {{"count", 0}, {"mean", nullptr}, {"median", nullptr}, {"p95", nullptr}, {"max", nullptr}};
  return {{"count", v.size()},
          {"mean", Mean(v)},
          {"median", Median(v)},
          {"p95", Quantile(v, 0.95)},
          {"max", *std::max_element(v.begin(), v.end())}};
}

double ShareAtMost(const std::vector<double>& values, double limit) {
  const auto v = Finite(values);
  if (v.empty()) return 0.0;
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double x) { return x <= limit; })) / v.size();
}

void RunBenchVision(const BenchVisionArgs& args) {
  const std::string cmd = "bench vision";
  const vision::Species species = OrFail(cmd, vision::ParseSpecies(args.species));
  if (args.scenes < 1 || args.scenes > 100000) {
    Fail(cmd, MakeError(ErrorCode::kInvalidArgument, "--scenes must be in [1, 100000]"));
  }
  if (args.json_out.empty()) Fail(cmd, MakeError(ErrorCode::kInvalidArgument, "--json OUT.json is required"));
  const fs::path json_path(args.json_out);
  const fs::path dir = json_path.has_parent_path() ? json_path.parent_path() : fs::path(".");
  const std::string stem = json_path.stem().string();
  OrFail(cmd, EnsureDirectory(dir));

  const auto scene_options = robot::sim::SceneOptions::ForSpecies(species);
  const auto renderer = OrFail(cmd, robot::sim::SceneRenderer::Create(scene_options.camera));
  VisionEvalOptions eval_options;
  eval_options.species = species;
  if (species == vision::Species::kChrysanthemum) {
    eval_options.methods.push_back(vision::SegmentationMethod::kFcm);
    if (!args.no_pixel_fcm) eval_options.methods.push_back(vision::SegmentationMethod::kFcmPixel);
  }

  std::map<std::string, std::vector<vision::PixelScores>> seg_scores;
  std::map<std::string, std::vector<double>> seg_ms;
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> detect_ms;
  std::vector<double> render_ms;
  std::vector<FlowerEval> flowers;
  int targets = 0;
  int matched_targets = 0;
  int detections = 0;
  int matched_detections = 0;
  json per_scene = json::array();
  std::vector<cv::Mat> examples;

  ProgressBar bar("bench vision");
  for (int i = 0; i < args.scenes; ++i) {
    const uint64_t seed = args.seed + static_cast<uint64_t>(i);
    bar.Update(static_cast<double>(i) / args.scenes, "scene " + std::to_string(i + 1) + "/" + std::to_string(args.scenes));
    Stopwatch watch;
    const auto world = OrFail(cmd, robot::sim::GenerateWorld(scene_options, seed));
    const auto view = OrFail(cmd, renderer.Render(world, world.framing_camera_from_world));
    render_ms.push_back(watch.ElapsedMs());
    const SceneEval eval = OrFail(cmd, EvaluateView(view, eval_options));
    json scene = {{"seed", seed}, {"targets", eval.targets}, {"matched_targets", eval.matched_targets},
                  {"detections", eval.detections}, {"matched_detections", eval.matched_detections}};
    json f1 = json::object();
    for (const auto& [method, s] : eval.segmentation) {
      seg_scores[method].push_back(s);
      f1[method] = s.f1;
    }
    for (const auto& [method, ms] : eval.segmentation_ms) seg_ms[method].push_back(ms);
    for (const auto& t : eval.detect_timings) stage_ms[t.stage].push_back(t.ms);
    detect_ms.push_back(eval.detect_ms);
    json errors = json::array();
    for (const auto& f : eval.flowers) {
      flowers.push_back(f);
      errors.push_back(std::isfinite(f.orientation_error_deg) ? json(f.orientation_error_deg) : json(nullptr));
    }
    scene["segmentation_f1"] = f1;
    scene["orientation_errors_deg"] = errors;
    per_scene.push_back(scene);
    targets += eval.targets;
    matched_targets += eval.matched_targets;
    detections += eval.detections;
    matched_detections += eval.matched_detections;
    if (static_cast<int>(examples.size()) < args.examples) {
      examples.push_back(OrFail(cmd, TruthOverlay(view, eval.detection)));
    }
  }
  bar.Finish();

  std::vector<double> orientation_errors;
  std::vector<double> pistil_errors;
  std::vector<double> centre_errors;
  std::vector<double> stamen_errors;
  std::vector<double> tilt_errors;
  int missing_pistil = 0;
  for (const auto& f : flowers) {
    orientation_errors.push_back(f.orientation_error_deg);
    pistil_errors.push_back(f.pistil_error_px);
    centre_errors.push_back(f.centre_error_px);
    stamen_errors.push_back(f.stamen_error_px);
    tilt_errors.push_back(std::abs(f.tilt_est_deg - f.tilt_true_deg));
    if (!f.pistil_found) ++missing_pistil;
  }
  // Orientation by tilt band: low tilts have short arrows and are the hard cases.
  json by_tilt = json::array();
  for (double lo = 0.0; lo < 90.0; lo += 15.0) {
    std::vector<double> band;
    for (const auto& f : flowers) {
      if (f.tilt_true_deg >= lo && f.tilt_true_deg < lo + 15.0) band.push_back(f.orientation_error_deg);
    }
    if (band.empty()) continue;
    by_tilt.push_back({{"tilt_lo_deg", lo}, {"tilt_hi_deg", lo + 15.0}, {"count", band.size()},
                       {"mean_deg", Finite(band).empty() ? json(nullptr) : json(Mean(Finite(band)))},
                       {"within_5deg", ShareAtMost(band, 5.0)}});
  }
  // ... and by true arrow length |AB|: a fixed key-point error costs more angle on a short arrow.
  json by_arrow = json::array();
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{{0, 4}, {4, 8}, {8, 12}, {12, 1e9}}) {
    std::vector<double> band;
    for (const auto& f : flowers) {
      if (f.arrow_length_px >= lo && f.arrow_length_px < hi) band.push_back(f.orientation_error_deg);
    }
    if (band.empty()) continue;
    by_arrow.push_back({{"arrow_lo_px", lo}, {"arrow_hi_px", hi >= 1e9 ? json(nullptr) : json(hi)},
                        {"count", band.size()},
                        {"median_deg", Finite(band).empty() ? json(nullptr) : json(Median(Finite(band)))},
                        {"within_5deg", ShareAtMost(band, 5.0)}});
  }
  json segmentation = json::object();
  for (const auto& [method, scores] : seg_scores) {
    const auto mean = vision::MeanScores(scores);
    segmentation[method] = {{"precision", mean.precision}, {"recall", mean.recall}, {"f1", mean.f1},
                            {"ms", {{"median", Median(seg_ms[method])}, {"p95", Quantile(seg_ms[method], 0.95)}}}};
  }
  json timings = json::object();
  for (const auto& [stage, ms] : stage_ms) timings[stage] = {{"median", Median(ms)}, {"p95", Quantile(ms, 0.95)}};
  timings["total"] = {{"median", Median(detect_ms)}, {"p95", Quantile(detect_ms, 0.95)}};
  timings["render"] = {{"median", Median(render_ms)}, {"p95", Quantile(render_ms, 0.95)}};

  const auto f1_of = [&](const char* m) { return seg_scores.count(m) ? vision::MeanScores(seg_scores[m]).f1 : 0.0; };
  const double within5 = ShareAtMost(orientation_errors, 5.0);
  const auto finite_orientation = Finite(orientation_errors);
  const double mean_orientation = finite_orientation.empty() ? NAN : Mean(finite_orientation);
  const bool passed = f1_of("twolevel") >= 0.95 && f1_of("otsu") < f1_of("twolevel") && within5 >= 0.95 &&
                      std::isfinite(mean_orientation) && mean_orientation <= 2.5;
  // Missing pistils count as orientation failures in the share (they are not within 5 deg).
  const double within5_all = flowers.empty() ? 0.0 : within5 * finite_orientation.size() / flowers.size();

  const std::string orientation_png = stem + "-orientation.png";
  const std::string pistil_png = stem + "-pistil.png";
  const std::string seg_png = stem + "-segmentation.png";
  const std::string examples_png = stem + "-examples.png";
  HistogramPlot orientation_plot{"Orientation error (A->B vs truth), " + args.species, "degrees", 0.0, 30.0, 30, 5.0, "within"};
  OrFail(cmd, WriteImage(dir / orientation_png, PlotHistogram(orientation_errors, orientation_plot)));
  HistogramPlot pistil_plot{"Pistil point A error, " + args.species, "pixels", 0.0, 10.0, 40, 2.0, "within"};
  OrFail(cmd, WriteImage(dir / pistil_png, PlotHistogram(pistil_errors, pistil_plot)));
  std::vector<Bar> bars;
  for (const auto& [method, scores] : seg_scores) bars.push_back({method + " F1", vision::MeanScores(scores).f1});
  OrFail(cmd, WriteImage(dir / seg_png, PlotBars(bars, "Segmentation F1 (mean per scene), " + args.species, 1.0)));
  if (!examples.empty()) OrFail(cmd, WriteImage(dir / examples_png, Montage(examples, 3, 426)));

  const json j = {
      {"species", args.species},
      {"scenes", args.scenes},
      {"seed", args.seed},
      {"matching", "detection region vs visible true flower, IoU >= 0.3, one-to-one by decreasing IoU; targets: "
                   "visible fraction >= 0.6, >= 300 visible px, pistil visible"},
      {"segmentation", segmentation},
      {"detection",
       {{"targets", targets}, {"matched_targets", matched_targets},
        {"recall", targets > 0 ? static_cast<double>(matched_targets) / targets : 0.0},
        {"detections", detections}, {"matched_detections", matched_detections},
        {"precision", detections > 0 ? static_cast<double>(matched_detections) / detections : 0.0}}},
      {"orientation",
       {{"errors_deg", Distribution(orientation_errors)}, {"within_5deg", within5},
        {"within_5deg_counting_missing_pistils", within5_all}, {"missing_pistil", missing_pistil},
        {"by_tilt", by_tilt}, {"by_arrow_length", by_arrow}}},
      {"tilt_abs_error_deg", Distribution(tilt_errors)},
      {"pistil_error_px", Distribution(pistil_errors)},
      {"centre_error_px", Distribution(centre_errors)},
      {"stamen_error_px", Distribution(stamen_errors)},
      {"timings_ms", timings},
      {"targets",
       {{"twolevel_f1", f1_of("twolevel")}, {"twolevel_f1_min", 0.95}, {"otsu_f1", f1_of("otsu")},
        {"best_f1", f1_of("best")}, {"orientation_within_5deg", within5}, {"orientation_within_5deg_min", 0.95},
        {"orientation_mean_deg", std::isfinite(mean_orientation) ? json(mean_orientation) : json(nullptr)},
        {"orientation_mean_max_deg", 2.5}, {"passed", passed}}},
      {"report", stem + ".md"},
      {"plots", {orientation_png, pistil_png, seg_png, examples_png}},
      {"per_scene", per_scene},
  };
  OrFail(cmd, WriteJsonFile(json_path, j));

  // The Markdown report.
  std::ofstream md(dir / (stem + ".md"));
  char line[512];
  md << "# 2D vision on " << args.scenes << " rendered " << args.species << " scenes (seeds " << args.seed << ".."
     << args.seed + args.scenes - 1 << ")\n\n";
  md << "Rerun: `anthesis bench vision --species " << args.species << " --scenes " << args.scenes << " --seed "
     << args.seed << " --json " << json_path.filename().string() << "`\n\n";
  md << "## Segmentation (pixel scores against the rendered instance mask, mean per scene)\n\n"
     << "| method | precision | recall | F1 | ms median | ms p95 |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [method, s] : segmentation.items()) {
    std::snprintf(line, sizeof(line), "| %s | %.4f | %.4f | %.4f | %.2f | %.2f |\n", method.c_str(),
                  s["precision"].get<double>(), s["recall"].get<double>(), s["f1"].get<double>(),
                  s["ms"]["median"].get<double>(), s["ms"]["p95"].get<double>());
    md << line;
  }
  md << "\n![segmentation](" << seg_png << ")\n\n## Detection (per flower)\n\n";
  std::snprintf(line, sizeof(line), "Recall %.4f (%d of %d target flowers), precision %.4f (%d of %d detections).\n\n",
                j["detection"]["recall"].get<double>(), matched_targets, targets,
                j["detection"]["precision"].get<double>(), matched_detections, detections);
  md << line << "Matching: " << j["matching"].get<std::string>() << ".\n\n## Growth orientation (arrow A -> B)\n\n";
  const auto& od = j["orientation"]["errors_deg"];
  if (od["count"].get<int>() > 0) {
    std::snprintf(line, sizeof(line),
                  "%d matched flowers with a pistil (%d without): within 5 deg %.1f %%, mean deviation %.2f deg, "
                  "median %.2f, p95 %.2f, max %.2f deg. Paper C: 86.7 %%, 3.89 deg.\n\n",
                  od["count"].get<int>(), missing_pistil, 100.0 * within5, od["mean"].get<double>(),
                  od["median"].get<double>(), od["p95"].get<double>(), od["max"].get<double>());
    md << line;
  }
  md << "| true tilt | flowers | mean error (deg) | within 5 deg |\n| --- | --- | --- | --- |\n";
  for (const auto& b : by_tilt) {
    std::snprintf(line, sizeof(line), "| %.0f-%.0f deg | %d | %s | %.1f %% |\n", b["tilt_lo_deg"].get<double>(),
                  b["tilt_hi_deg"].get<double>(), b["count"].get<int>(),
                  b["mean_deg"].is_null() ? "-" : std::to_string(b["mean_deg"].get<double>()).substr(0, 5).c_str(),
                  100.0 * b["within_5deg"].get<double>());
    md << line;
  }
  md << "\n| true arrow \\|AB\\| | flowers | median error (deg) | within 5 deg |\n| --- | --- | --- | --- |\n";
  for (const auto& b : by_arrow) {
    std::snprintf(line, sizeof(line), "| %s px | %d | %s | %.1f %% |\n",
                  b["arrow_hi_px"].is_null() ? (">= " + std::to_string(static_cast<int>(b["arrow_lo_px"].get<double>()))).c_str()
                                             : (std::to_string(static_cast<int>(b["arrow_lo_px"].get<double>())) + "-" +
                                                std::to_string(static_cast<int>(b["arrow_hi_px"].get<double>()))).c_str(),
                  b["count"].get<int>(),
                  b["median_deg"].is_null() ? "-" : std::to_string(b["median_deg"].get<double>()).substr(0, 5).c_str(),
                  100.0 * b["within_5deg"].get<double>());
    md << line;
  }
  md << "\n![orientation](" << orientation_png << ")\n\n## Key points\n\n";
  for (const auto& [name, key] : std::vector<std::pair<std::string, std::string>>{
           {"pistil A (px)", "pistil_error_px"}, {"ellipse centre B (px)", "centre_error_px"},
           {"stamen centroid (px)", "stamen_error_px"}, {"tilt (deg)", "tilt_abs_error_deg"}}) {
    const auto& d = j[key];
    if (d["count"].get<int>() == 0) continue;
    std::snprintf(line, sizeof(line), "- %s: mean %.2f, median %.2f, p95 %.2f (n = %d)\n", name.c_str(),
                  d["mean"].get<double>(), d["median"].get<double>(), d["p95"].get<double>(), d["count"].get<int>());
    md << line;
  }
  md << "\n![pistil](" << pistil_png << ")\n\n## Timings per frame (ms, this machine)\n\n| stage | median | p95 |\n| --- | --- | --- |\n";
  for (const auto& [stage, t] : timings.items()) {
    std::snprintf(line, sizeof(line), "| %s | %.3f | %.3f |\n", stage.c_str(), t["median"].get<double>(),
                  t["p95"].get<double>());
    md << line;
  }
  md << "\n## Examples\n\nDetections (magenta mask, cyan contour, green ellipse, red A, orange arrow A->B) with the "
        "truth (green dot = true A, black arrow = true A->B).\n\n![examples](" << examples_png << ")\n";
  md.close();

  std::printf("%s, %d scenes: twolevel F1 %.4f, otsu F1 %.4f, best F1 %.4f\n", args.species.c_str(), args.scenes,
              f1_of("twolevel"), f1_of("otsu"), f1_of("best"));
  if (species == vision::Species::kChrysanthemum) {
    std::printf("  fcm F1 %.4f", f1_of("fcm"));
    if (!args.no_pixel_fcm) std::printf(", fcm-pixel F1 %.4f", f1_of("fcm-pixel"));
    std::printf("\n");
  }
  std::printf("detection: recall %.3f (%d/%d), precision %.3f (%d/%d)\n", j["detection"]["recall"].get<double>(),
              matched_targets, targets, j["detection"]["precision"].get<double>(), matched_detections, detections);
  std::printf("orientation: %.1f %% within 5 deg, mean %.2f deg (%d flowers, %d without pistil)\n", 100.0 * within5,
              mean_orientation, static_cast<int>(finite_orientation.size()), missing_pistil);
  std::printf("detect per frame: median %.2f ms, p95 %.2f ms\n", Median(detect_ms), Quantile(detect_ms, 0.95));
  std::printf("targets %s; report %s\n", passed ? "met" : "NOT MET", (dir / (stem + ".md")).string().c_str());
}

}  // namespace

void RegisterBenchVisionCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchVisionArgs>();
  auto* cmd = bench.add_subcommand("vision", "2D vision on rendered scenes against ground truth (report + plots)");
  cmd->add_option("--species", args->species, "cantaloupe or chrysanthemum")
      ->check(CLI::IsMember({"cantaloupe", "chrysanthemum"}))
      ->capture_default_str();
  cmd->add_option("--scenes", args->scenes, "Number of scenes to render and score")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the first scene (scene i uses seed + i)")->capture_default_str();
  cmd->add_option("--json", args->json_out, "Output JSON; OUT.md and OUT-*.png are written beside it")->required();
  cmd->add_option("--examples", args->examples, "Example overlays in the report")->capture_default_str();
  cmd->add_flag("--no-pixel-fcm", args->no_pixel_fcm, "Chrysanthemum: skip the slow pixel-wise FCM");
  cmd->callback([args] { RunBenchVision(*args); });
}

}  // namespace anthesis::cli
