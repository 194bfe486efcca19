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
  std::string overlay_dir;  // every scene's truth overlay, full size, when set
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
  if (!args.overlay_dir.empty()) OrFail(cmd, EnsureDirectory(args.overlay_dir));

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
  json missed = json::array();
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
    for (auto f : eval.flowers) {
      f.seed = seed;
      flowers.push_back(f);
      errors.push_back(std::isfinite(f.orientation_error_deg) ? json(f.orientation_error_deg) : json(nullptr));
    }
    for (const auto& m : eval.missed) {
      missed.push_back({{"seed", seed},
                        {"truth_id", m.truth_id},
                        {"light", robot::sim::LightPresetName(world.lighting.preset)},
                        {"exposure", world.imaging.exposure},
                        {"visible_fraction", m.visible_fraction},
                        {"visible_px", m.visible_px},
                        {"segmented_fraction", m.segmented_fraction},
                        {"cover_fraction", m.cover_fraction},
                        {"cover_iou", m.cover_iou},
                        {"cover_matched_other", m.cover_matched_other},
                        {"detections_touching", m.detections_touching}});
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
    if (!args.overlay_dir.empty()) {
      OrFail(cmd, WriteImage(fs::path(args.overlay_dir) / ("scene_" + std::to_string(seed) + ".png"),
                             OrFail(cmd, TruthOverlay(view, eval.detection))));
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
  // Orientation by tilt band (low tilts have short arrows and round outlines: the hard cases)
  // and by true arrow length |AB|, for the product's estimate and paper C's arrow.
  const auto band_stats = [&](double FlowerEval::*error, double FlowerEval::*key, double lo, double hi) {
    std::vector<double> band;
    for (const auto& f : flowers) {
      if (f.*key >= lo && f.*key < hi) band.push_back(f.*error);
    }
    const auto fin = Finite(band);
    return json{{"count", band.size()},
                {"mean_deg", fin.empty() ? json(nullptr) : json(Mean(fin))},
                {"median_deg", fin.empty() ? json(nullptr) : json(Median(fin))},
                {"within_5deg", ShareAtMost(band, 5.0)}};
  };
  const auto bands = [&](double FlowerEval::*error) {
    json by_tilt = json::array();
    for (double lo = 0.0; lo < 90.0; lo += 15.0) {
      json b = band_stats(error, &FlowerEval::tilt_true_deg, lo, lo + 15.0);
      if (b["count"].get<size_t>() == 0) continue;
      b["tilt_lo_deg"] = lo;
      b["tilt_hi_deg"] = lo + 15.0;
      by_tilt.push_back(b);
    }
    json by_arrow = json::array();
    for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{{0, 4}, {4, 8}, {8, 12}, {12, 1e9}}) {
      json b = band_stats(error, &FlowerEval::arrow_length_px, lo, hi);
      if (b["count"].get<size_t>() == 0) continue;
      b["arrow_lo_px"] = lo;
      b["arrow_hi_px"] = hi >= 1e9 ? json(nullptr) : json(hi);
      by_arrow.push_back(b);
    }
    return std::make_pair(by_tilt, by_arrow);
  };
  const auto [by_tilt, by_arrow] = bands(&FlowerEval::orientation_error_deg);
  const auto [paper_by_tilt, paper_by_arrow] = bands(&FlowerEval::paper_orientation_error_deg);
  std::vector<double> paper_errors;
  std::vector<double> axis_errors;
  std::vector<double> growth_tilt_errors;
  std::vector<double> axis_3d_errors;
  json flower_list = json::array();
  for (const auto& f : flowers) {
    paper_errors.push_back(f.paper_orientation_error_deg);
    axis_errors.push_back(f.axis_error_deg);
    growth_tilt_errors.push_back(std::abs(f.growth_tilt_est_deg - f.tilt_true_deg));
    axis_3d_errors.push_back(f.axis_in_camera_error_deg);
    const auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    const auto point = [](const cv::Point2d& p) { return json::array({p.x, p.y}); };
    flower_list.push_back({{"seed", f.seed}, {"truth_id", f.truth_id}, {"iou", f.iou},
                           {"visible_fraction", f.visible_fraction}, {"tilt_true_deg", f.tilt_true_deg},
                           {"arrow_length_px", f.arrow_length_px}, {"orientation_true_deg", f.orientation_true_deg},
                           {"orientation_error_deg", num(f.orientation_error_deg)},
                           {"paper_orientation_error_deg", num(f.paper_orientation_error_deg)},
                           {"arrow_error_deg", num(f.arrow_error_deg)}, {"axis_error_deg", num(f.axis_error_deg)}, {"axis_side_error_deg", num(f.axis_side_error_deg)},
                           {"tilt_est_deg", f.tilt_est_deg}, {"growth_tilt_est_deg", num(f.growth_tilt_est_deg)},
                           {"axis_ratio", f.axis_ratio}, {"asymmetry", f.asymmetry},
                           {"sign_confidence", f.sign_confidence}, {"growth_source", f.growth_source},
                           {"axis_in_camera_error_deg", num(f.axis_in_camera_error_deg)},
                           {"pistil_error_px", num(f.pistil_error_px)}, {"centre_error_px", f.centre_error_px},
                           {"orientation_est_deg", num(f.orientation_est_deg)}, {"growth_axis_deg", num(f.growth_axis_deg)},
                           {"pistil_px", point(f.pistil_est_px)}, {"pistil_true_px", point(f.pistil_true_px)},
                           {"centre_px", point(f.centre_est_px)}, {"centre_true_px", point(f.centre_true_px)},
                           {"ellipse_centre_px", point(f.ellipse_centre_px)}, {"semi_major_px", f.semi_major_px}});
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
  HistogramPlot orientation_plot{"Growth orientation error vs truth, " + args.species, "degrees", 0.0, 30.0, 30, 5.0, "within"};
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
        {"by_tilt", by_tilt}, {"by_arrow_length", by_arrow},
        {"paper",
         {{"method", "paper C: image angle of A -> AMS ellipse centre B"},
          {"errors_deg", Distribution(paper_errors)}, {"within_5deg", ShareAtMost(paper_errors, 5.0)},
          {"by_tilt", paper_by_tilt}, {"by_arrow_length", paper_by_arrow}}},
        {"axis_only_errors_deg", Distribution(axis_errors)}}},
      {"growth_tilt_abs_error_deg", Distribution(growth_tilt_errors)},
      {"axis_in_camera_error_deg", Distribution(axis_3d_errors)},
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
      {"flowers", flower_list},
      {"missed", missed},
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
  md << line << "Matching: " << j["matching"].get<std::string>() << ".\n\n## Growth orientation (silhouette moments in the pistil-facing view, fused with A -> B)\n\n";
  const auto& od = j["orientation"]["errors_deg"];
  if (od["count"].get<int>() > 0) {
    std::snprintf(line, sizeof(line),
                  "%d matched flowers with a pistil (%d without): within 5 deg %.1f %%, mean deviation %.2f deg, "
                  "median %.2f, p95 %.2f, max %.2f deg. Paper C: 86.7 %%, 3.89 deg.\n\n",
                  od["count"].get<int>(), missing_pistil, 100.0 * within5, od["mean"].get<double>(),
                  od["median"].get<double>(), od["p95"].get<double>(), od["max"].get<double>());
    md << line;
  }
  const auto num_or_dash = [](const json& v) {
    if (v.is_null()) return std::string("-");
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.2f", v.get<double>());
    return std::string(buf);
  };
  md << "Paper C's arrow A -> ellipse centre B on the same flowers: within 5 deg "
     << num_or_dash(json(100.0 * j["orientation"]["paper"]["within_5deg"].get<double>())) << " %, mean "
     << num_or_dash(j["orientation"]["paper"]["errors_deg"]["mean"]) << " deg.\n\n";
  md << "| true tilt | flowers | mean error (deg) | within 5 deg | paper C mean | paper C within 5 deg |\n"
        "| --- | --- | --- | --- | --- | --- |\n";
  for (size_t i = 0; i < by_tilt.size(); ++i) {
    const auto& b = by_tilt[i];
    const auto& p = paper_by_tilt[i];
    std::snprintf(line, sizeof(line), "| %.0f-%.0f deg | %d | %s | %.1f %% | %s | %.1f %% |\n",
                  b["tilt_lo_deg"].get<double>(), b["tilt_hi_deg"].get<double>(), b["count"].get<int>(),
                  num_or_dash(b["mean_deg"]).c_str(), 100.0 * b["within_5deg"].get<double>(),
                  num_or_dash(p["mean_deg"]).c_str(), 100.0 * p["within_5deg"].get<double>());
    md << line;
  }
  md << "\n| true arrow \\|AB\\| | flowers | median error (deg) | within 5 deg | paper C median | paper C within 5 deg |\n"
        "| --- | --- | --- | --- | --- | --- |\n";
  for (size_t i = 0; i < by_arrow.size(); ++i) {
    const auto& b = by_arrow[i];
    const auto& p = paper_by_arrow[i];
    const int lo = static_cast<int>(b["arrow_lo_px"].get<double>());
    const std::string range = b["arrow_hi_px"].is_null()
                                  ? ">= " + std::to_string(lo)
                                  : std::to_string(lo) + "-" + std::to_string(static_cast<int>(b["arrow_hi_px"].get<double>()));
    std::snprintf(line, sizeof(line), "| %s px | %d | %s | %.1f %% | %s | %.1f %% |\n", range.c_str(),
                  b["count"].get<int>(), num_or_dash(b["median_deg"]).c_str(), 100.0 * b["within_5deg"].get<double>(),
                  num_or_dash(p["median_deg"]).c_str(), 100.0 * p["within_5deg"].get<double>());
    md << line;
  }
  const auto& a3 = j["axis_in_camera_error_deg"];
  if (a3["count"].get<int>() > 0) {
    md << "\n3D growth axis (monocular, from the orientation and the pistil-facing view's axis ratio) vs the truth: "
          "median "
       << num_or_dash(a3["median"]) << " deg, p95 " << num_or_dash(a3["p95"]) << " deg (n = " << a3["count"].get<int>()
       << ").\n";
  }
  md << "\n![orientation](" << orientation_png << ")\n\n## Key points\n\n";
  for (const auto& [name, key] : std::vector<std::pair<std::string, std::string>>{
           {"pistil A (px)", "pistil_error_px"}, {"centre B, petal tips or ellipse (px)", "centre_error_px"},
           {"stamen centroid (px)", "stamen_error_px"}, {"tilt, paper C's AMS ellipse (deg)", "tilt_abs_error_deg"},
           {"tilt, silhouette moments (deg)", "growth_tilt_abs_error_deg"}}) {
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
  cmd->add_option("--overlay-dir", args->overlay_dir,
                  "Also write every scene's detections with the truth, full size, as DIR/scene_SEED.png");
  cmd->add_flag("--no-pixel-fcm", args->no_pixel_fcm, "Chrysanthemum: skip the slow pixel-wise FCM");
  cmd->callback([args] { RunBenchVision(*args); });
}

}  // namespace anthesis::cli
