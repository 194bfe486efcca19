// `anthesis bench locate`: 3D flower localisation against the simulated world's ground truth
// (rendered view pairs at known poses): paper C's cantaloupe criterion on two views of a moved
// camera, paper H's chrysanthemum depth errors by distance and matching rate on a binocular
// head, each with the 2D detector's key points and with the true ones (the stereo stage alone),
// plus a baseline sweep, plots and a Markdown report. Fields: docs/json/bench-locate.md.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "calibration/base/timing.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/locate_eval.h"
#include "gui/cli/stereo_chart.h"

namespace anthesis::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kCommand = "bench locate";

struct BenchArgs {
  std::string species = "both";
  int scenes = 100;
  int sweep_scenes = 15;
  int seed = 1;
  std::string json_out;
  std::string report;
  std::string keypoints = "both";
  std::string cantaloupe_baselines = "10,20,30,45,60";
  std::string chrysanthemum_baselines = "25,48.49,75";
  double cantaloupe_baseline_mm = 30.0;
  double chrysanthemum_baseline_mm = 48.49;
  bool no_sweep = false;
  bool no_noise = false;
  int threads = 0;
  int coarse_window_px = vision::LocatorOptions{}.coarse_window_px;
  int two_view_run_in_px = vision::LocatorOptions{}.two_view_run_in_px;
  std::string axis_mode = "fused";
  bool no_guided = false;
  std::string stamens = "yellowness";  // chrysanthemum stamen source: yellowness or fcm (paper H)
  bool centroid_epipolar = false;      // binocular: the centroid epipolar rule alone (session 6)
  bool no_nearby_stamens = false;      // binocular chrysanthemum: no nearby discs for stamenless detections
  bool no_patch_tie_break = false;     // binocular: centroid ties stay ambiguous (session 7)
};

Expected<std::vector<double>> ParseList(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !(v > 0.0)) throw std::invalid_argument(item);
      values.push_back(v);
    } catch (const std::exception&) {
      return MakeError(ErrorCode::kInvalidArgument, "'" + text + "' is not a list of positive numbers");
    }
  }
  if (values.empty()) return MakeError(ErrorCode::kInvalidArgument, "empty list '" + text + "'");
  return values;
}

struct Bucket {
  double lo;
  double hi;
};

std::vector<Bucket> Buckets(double lo, double hi, double step) {
  std::vector<Bucket> b;
  for (double x = lo; x < hi - 1e-9; x += step) b.push_back({x, std::min(x + step, hi)});
  return b;
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double Max(const std::vector<double>& v) {
  double m = std::nan("");
  for (double x : v) m = std::isnan(m) ? x : std::max(m, x);
  return m;
}

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json SummaryJson(const LocateSummary& s, bool binocular) {
  json j = {{"eligible", s.eligible},
            {"detected", s.detected},
            {"located", s.located},
            {"median_axis_error_deg", Num(s.median_axis_error_deg)},
            {"mean_abs_depth_error_mm", Num(s.mean_abs_depth_error_mm)},
            {"median_stereo_ms", s.median_stereo_ms},
            {"median_total_ms", s.median_total_ms},
            {"median_stereo_cpu_ms", s.median_stereo_cpu_ms},
            {"median_total_cpu_ms", s.median_total_cpu_ms},
            {"median_stage_ms",
             {{"detect", s.median_detect_ms},
              {"rectify", s.median_rectify_ms},
              {"disparity", s.median_disparity_ms},
              {"locate", s.median_locate_ms}}}};
  if (binocular) {
    j["correct_matches"] = s.correct_matches;
    j["matching_rate"] = s.matching_rate;
    j["matching_rate_detected"] = s.matching_rate_detected;
    j["guided_matches"] = s.guided;
    j["located_undetected"] = s.located_undetected;
  } else {
    j["successes"] = s.successes;
    j["success_rate"] = s.success_rate;
    j["success_rate_detected"] = s.success_rate_detected;
  }
  return j;
}

// Per-depth-bucket figures of one run (eligible flowers).
json BucketsJson(const LocateRun& run, const std::vector<Bucket>& buckets, bool binocular) {
  json out = json::array();
  for (const Bucket& b : buckets) {
    std::vector<double> dx, dy, dz, ae, actual, calculated, axis;
    int eligible = 0;
    int good = 0;
    for (const FlowerOutcome& f : run.flowers) {
      if (!f.eligible || f.depth_true_mm < b.lo || f.depth_true_mm >= b.hi) continue;
      ++eligible;
      good += binocular ? (f.correct_match ? 1 : 0) : (f.success ? 1 : 0);
      if (f.status != vision::LocateStatus::kLocated || !f.correct_match) continue;
      dx.push_back(std::abs(f.error_mm.x()));
      dy.push_back(std::abs(f.error_mm.y()));
      dz.push_back(std::abs(f.error_mm.z()));
      actual.push_back(f.depth_true_mm);
      calculated.push_back(f.depth_true_mm + f.error_mm.z());
      if (std::isfinite(f.axis_error_deg)) axis.push_back(f.axis_error_deg);
    }
    json j = {{"depth_min_mm", b.lo},
              {"depth_max_mm", b.hi},
              {"eligible", eligible},
              {"located", static_cast<int>(dz.size())},
              {"mean_abs_dx_mm", Num(Mean(dx))},
              {"mean_abs_dy_mm", Num(Mean(dy))},
              {"mean_abs_dz_mm", Num(Mean(dz))},
              {"max_abs_dz_mm", Num(Max(dz))},
              {"mean_actual_depth_mm", Num(Mean(actual))},
              {"mean_calculated_depth_mm", Num(Mean(calculated))},
              {"median_axis_error_deg", Num(axis.empty() ? std::nan("") : Median(axis))}};
    j[binocular ? "matching_rate" : "success_rate"] = eligible > 0 ? static_cast<double>(good) / eligible : 0.0;
    out.push_back(j);
  }
  return out;
}

json FlowersJson(const LocateRun& run) {
  json out = json::array();
  for (const FlowerOutcome& f : run.flowers) {
    out.push_back({{"seed", f.seed},
                   {"flower", f.flower_id},
                   {"depth_true_mm", f.depth_true_mm},
                   {"tilt_true_deg", f.tilt_true_deg},
                   {"visible_fraction", f.visible_fraction},
                   {"eligible", f.eligible},
                   {"detected", f.detected},
                   {"detected_left", f.detected_left},
                   {"detected_right", f.detected_right},
                   {"status", vision::LocateStatusName(f.status)},
                   {"match_method", f.match_method},
                   {"correct_match", f.correct_match},
                   {"keypoint_error_px", Num(f.pistil_px_error)},
                   {"error_mm", {Num(f.error_mm.x()), Num(f.error_mm.y()), Num(f.error_mm.z())}},
                   {"depth_sigma_mm", Num(f.depth_sigma_mm)},
                   {"axis_error_deg", Num(f.axis_error_deg)},
                   {"axis_source", f.axis_source},
                   {"success", f.success},
                   {"reason", f.reason}});
  }
  return out;
}

struct SpeciesOutcome {
  json json_out;
  std::string markdown;
  std::vector<ChartSeries> error_vs_distance;
  std::vector<ChartSeries> rate_vs_distance;
  ChartSeries error_vs_baseline;
};

Expected<SpeciesOutcome> RunSpecies(vision::Species species, const BenchArgs& a, ProgressBar& bar, double from,
                                    double to) {
  const bool binocular = species == vision::Species::kChrysanthemum;
  LocateEvalOptions o;
  o.species = species;
  o.scenes = a.scenes;
  o.first_seed = static_cast<uint64_t>(a.seed);
  o.sensor_effects = !a.no_noise;
  o.threads = a.threads;
  o.locator.coarse_window_px = a.coarse_window_px;
  o.locator.two_view_run_in_px = a.two_view_run_in_px;
  o.locator.guided_matching = !a.no_guided;
  o.locator.detector.stamen.source =
      a.stamens == "fcm" ? vision::StamenSource::kFcm : vision::StamenSource::kYellowness;
  if (a.centroid_epipolar) o.locator.matching.part_hidden_row_fraction = 0.0;
  o.locator.stamen_near_stamenless = !a.no_nearby_stamens;
  o.locator.patch_tie_break = !a.no_patch_tie_break;
  o.locator.axis_mode = a.axis_mode == "stereo"      ? vision::AxisMode::kStereo
                        : a.axis_mode == "monocular" ? vision::AxisMode::kMonocular
                                                     : vision::AxisMode::kFused;
  o.with_detector = a.keypoints != "truth";
  o.with_truth_keypoints = a.keypoints != "detector";
  if (binocular) {
    // Paper H's head as the harvester profile describes it: 640x480, f = 640 px, 48.49 mm.
    o.camera = calibration::CameraModel::Ideal(640, 480, 640.0, 319.5, 239.5);
    o.baseline_mm = a.chrysanthemum_baseline_mm;
  } else {
    o.motion_in_camera_mm = Eigen::Vector3d(a.cantaloupe_baseline_mm, 0.0, 0.0);
  }
  const double span = to - from;
  const Progress progress([&](double f, std::string_view stage) { bar.Update(from + span * 0.8 * f, std::string(stage)); },
                          nullptr);
  auto result = RunLocateEval(o, progress);
  if (!result.ok()) return result.error();

  SpeciesOutcome out;
  const std::string name = vision::SpeciesName(species);
  const std::vector<Bucket> buckets = binocular ? Buckets(150.0, 600.0, 50.0) : Buckets(200.0, 370.0, 42.5);
  json j = {{"species", name},
            {"scenes", result->pairs},
            {"mode", binocular ? "binocular" : "two-view"},
            {"camera", {{"fx", o.camera.fx}, {"fy", o.camera.fy}, {"cx", o.camera.cx}, {"cy", o.camera.cy},
                        {"width", o.camera.width}, {"height", o.camera.height}}},
            {"baseline_mm", binocular ? o.baseline_mm : o.motion_in_camera_mm.norm()}};
  std::ostringstream md;
  md << "## " << (binocular ? "Chrysanthemum, binocular (paper H)" : "Cantaloupe, two views of a moved camera (paper C)")
     << "\n\n" << result->pairs << " rendered pairs (seeds " << a.seed << ".." << a.seed + a.scenes - 1 << "), "
     << (binocular ? "baseline " : "camera move ") << (binocular ? o.baseline_mm : o.motion_in_camera_mm.norm())
     << " mm, " << (a.no_noise ? "clean renders" : "sensor noise and blur on") << ".\n\n";
  for (int source = 0; source < 2; ++source) {
    const std::optional<LocateRun>& run = source == 0 ? result->detector : result->truth;
    if (!run) continue;
    const std::string key = source == 0 ? "detector" : "truth_keypoints";
    const LocateSummary all = Summarise(*run);
    json r = SummaryJson(all, binocular);
    r["false_matches"] = run->false_matches;
    r["false_guided_matches"] = run->false_guided_matches;
    r["buckets"] = BucketsJson(*run, buckets, binocular);
    if (binocular) r["working_range_150_450"] = SummaryJson(Summarise(*run, 150.0, 450.0), true);
    r["flowers"] = FlowersJson(*run);
    j[key] = r;

    md << "### " << (source == 0 ? "With the 2D detector's key points" : "With the true 2D key points (stereo stage alone)")
       << "\n\n";
    if (binocular) {
      const LocateSummary range = Summarise(*run, 150.0, 450.0);
      md << "Matching rate " << 100.0 * all.matching_rate << " % of " << all.eligible
         << " flowers seen by both views (" << 100.0 * all.matching_rate_detected << " % of the " << all.detected
         << " detected in both; paper H: 85 %), " << run->false_matches << " false matches. Mean absolute depth "
         << "error " << range.mean_abs_depth_error_mm << " mm over 150-450 mm (target <= 5, paper < 14), "
         << all.mean_abs_depth_error_mm << " mm over 150-600 mm. Median time per pair: " << all.median_stereo_ms
         << " ms stereo, " << all.median_total_ms << " ms with detection (process CPU time, both threads: "
         << all.median_stereo_cpu_ms << " ms stereo, " << all.median_total_cpu_ms << " ms with detection).\n\n";
      md << "| distance (mm) | flowers | matched | mean actual d1 (mm) | mean calculated d2 (mm) | mean AE (mm) | max AE (mm) | mean RE |\n";
      md << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    } else {
      md << "Success (|dx|, |dy| < 3 mm and |dz| < 10 mm) " << 100.0 * all.success_rate << " % of " << all.eligible
         << " flowers with the pistil visible in both views (" << 100.0 * all.success_rate_detected << " % of the "
         << all.detected << " detected; paper C: 86.5 % lab, 83.1 % greenhouse, over the flowers it located); median "
         << "3D growth-axis error "
         << all.median_axis_error_deg << " deg (target <= 5). Median time per pair: " << all.median_stereo_ms
         << " ms stereo, " << all.median_total_ms << " ms with detection (process CPU time, both threads: "
         << all.median_stereo_cpu_ms << " ms stereo, " << all.median_total_cpu_ms << " ms with detection).\n\n";
      md << "| depth (mm) | flowers | located | success | mean abs dx (mm) | mean abs dy (mm) | mean abs dz (mm) | max abs dz (mm) | median axis error (deg) |\n";
      md << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    }
    ChartSeries error_series{source == 0 ? "detector" : "true key points", {}};
    ChartSeries rate_series{source == 0 ? "detector" : "true key points", {}};
    char line[512];
    for (const json& b : r["buckets"]) {
      const double lo = b["depth_min_mm"].get<double>();
      const double hi = b["depth_max_mm"].get<double>();
      auto v = [&](const char* k) { return b[k].is_null() ? std::nan("") : b[k].get<double>(); };
      const double mid = 0.5 * (lo + hi);
      if (binocular) {
        const double rel = v("mean_abs_dz_mm") / v("mean_actual_depth_mm");
        std::snprintf(line, sizeof(line), "| %.0f-%.0f | %d | %d | %.1f | %.1f | %.2f | %.2f | %.2f %% |\n", lo, hi,
                      b["eligible"].get<int>(), b["located"].get<int>(), v("mean_actual_depth_mm"),
                      v("mean_calculated_depth_mm"), v("mean_abs_dz_mm"), v("max_abs_dz_mm"), 100.0 * rel);
        rate_series.points.emplace_back(mid, 100.0 * b["matching_rate"].get<double>());
      } else {
        std::snprintf(line, sizeof(line), "| %.0f-%.0f | %d | %d | %.1f %% | %.2f | %.2f | %.2f | %.2f | %.1f |\n", lo,
                      hi, b["eligible"].get<int>(), b["located"].get<int>(), 100.0 * b["success_rate"].get<double>(),
                      v("mean_abs_dx_mm"), v("mean_abs_dy_mm"), v("mean_abs_dz_mm"), v("max_abs_dz_mm"),
                      v("median_axis_error_deg"));
        rate_series.points.emplace_back(mid, 100.0 * b["success_rate"].get<double>());
      }
      error_series.points.emplace_back(mid, v("mean_abs_dz_mm"));
      md << line;
    }
    md << "\n";
    out.error_vs_distance.push_back(error_series);
    out.rate_vs_distance.push_back(rate_series);
  }

  // Error against baseline: the stereo stage alone (true key points), fewer scenes.
  if (!a.no_sweep) {
    auto baselines = ParseList(binocular ? a.chrysanthemum_baselines : a.cantaloupe_baselines);
    if (!baselines.ok()) return baselines.error();
    json sweep = json::array();
    out.error_vs_baseline.label = name;
    LocateEvalOptions s = o;
    s.scenes = std::min(a.sweep_scenes, a.scenes);
    s.with_detector = false;
    s.with_truth_keypoints = true;
    for (size_t i = 0; i < baselines->size(); ++i) {
      const double b = (*baselines)[i];
      if (binocular) {
        s.baseline_mm = b;
      } else {
        s.motion_in_camera_mm = Eigen::Vector3d(b, 0.0, 0.0);
      }
      bar.Update(from + span * (0.8 + 0.2 * i / baselines->size()), name + " baseline " + std::to_string(b));
      auto swept = RunLocateEval(s);
      if (!swept.ok()) return swept.error();
      const LocateSummary sm = Summarise(*swept->truth);
      sweep.push_back({{"baseline_mm", b},
                       {"scenes", swept->pairs},
                       {"mean_abs_depth_error_mm", Num(sm.mean_abs_depth_error_mm)},
                       {binocular ? "matching_rate" : "success_rate", binocular ? sm.matching_rate : sm.success_rate},
                       {"median_axis_error_deg", Num(sm.median_axis_error_deg)}});
      out.error_vs_baseline.points.emplace_back(b, sm.mean_abs_depth_error_mm);
    }
    j["baseline_sweep"] = sweep;
    md << "Depth error against baseline (true key points, " << s.scenes << " scenes): ";
    for (const json& p : sweep) {
      md << p["baseline_mm"].get<double>() << " mm -> "
         << (p["mean_abs_depth_error_mm"].is_null() ? std::nan("") : p["mean_abs_depth_error_mm"].get<double>())
         << " mm; ";
    }
    md << "\n\n";
  }
  out.json_out = j;
  out.markdown = md.str();
  return out;
}

json Target(const std::string& name, double value, double limit, bool met, const std::string& unit) {
  return {{"name", name}, {"value", Num(value)}, {"limit", limit}, {"met", met}, {"unit", unit}};
}

void Run(const BenchArgs& a) {
  if (a.species != "both" && a.species != "cantaloupe" && a.species != "chrysanthemum") {
    Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--species must be cantaloupe, chrysanthemum or both"));
  }
  if (a.keypoints != "both" && a.keypoints != "detector" && a.keypoints != "truth") {
    Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--keypoints must be detector, truth or both"));
  }
  if (a.scenes < 1 || a.sweep_scenes < 1 || a.seed < 0) {
    Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--scenes and --sweep-scenes must be >= 1, --seed >= 0"));
  }
  if (!(a.cantaloupe_baseline_mm > 0.0) || !(a.chrysanthemum_baseline_mm > 0.0)) {
    Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "baselines must be > 0 mm"));
  }
  std::vector<vision::Species> species;
  if (a.species != "chrysanthemum") species.push_back(vision::Species::kCantaloupe);
  if (a.species != "cantaloupe") species.push_back(vision::Species::kChrysanthemum);

  ProgressBar bar("bench locate");
  json out = {{"scenes", a.scenes}, {"first_seed", a.seed}, {"keypoints", a.keypoints}, {"species", json::array()}};
  json targets = json::array();
  std::string markdown = "# 3D flower localisation against the simulated ground truth\n\n"
                         "Produced by `anthesis bench locate --scenes " + std::to_string(a.scenes) + " --seed " +
                         std::to_string(a.seed) + "`. Errors are located minus true pistil position in the reference "
                         "camera frame (x right, y down, z forward, mm).\n\n";
  std::vector<ChartSeries> error_distance;
  std::vector<ChartSeries> rate_distance;
  std::vector<ChartSeries> error_baseline;
  for (size_t i = 0; i < species.size(); ++i) {
    const double from = static_cast<double>(i) / species.size();
    const double to = static_cast<double>(i + 1) / species.size();
    const SpeciesOutcome s = OrFail(kCommand, RunSpecies(species[i], a, bar, from, to));
    out["species"].push_back(s.json_out);
    markdown += s.markdown;
    const std::string name = vision::SpeciesName(species[i]);
    for (ChartSeries c : s.error_vs_distance) {
      c.label = name + ", " + c.label;
      error_distance.push_back(c);
    }
    for (ChartSeries c : s.rate_vs_distance) {
      c.label = name + ", " + c.label;
      rate_distance.push_back(c);
    }
    if (!s.error_vs_baseline.points.empty()) error_baseline.push_back(s.error_vs_baseline);
    const bool binocular = species[i] == vision::Species::kChrysanthemum;
    for (const char* key : {"detector", "truth_keypoints"}) {
      if (!s.json_out.contains(key)) continue;
      const json& r = s.json_out[key];
      const std::string tag = std::string(" (") + (std::string(key) == "detector" ? "detector" : "true key points") + ")";
      auto v = [&](const json& x, const char* k) { return x[k].is_null() ? std::nan("") : x[k].get<double>(); };
      if (binocular) {
        const double ae = v(r["working_range_150_450"], "mean_abs_depth_error_mm");
        targets.push_back(Target("chrysanthemum mean |dz| <= 5 mm over 150-450 mm" + tag, ae, 5.0, ae <= 5.0, "mm"));
        const double rate = r["matching_rate"].get<double>();
        targets.push_back(Target("chrysanthemum matching rate >= 95 %" + tag, rate, 0.95, rate >= 0.95, "share"));
      } else {
        const double rate = r["success_rate"].get<double>();
        targets.push_back(Target("cantaloupe success >= 95 % (paper C criterion)" + tag, rate, 0.95, rate >= 0.95, "share"));
        const double axis = v(r, "median_axis_error_deg");
        targets.push_back(Target("cantaloupe median 3D growth-axis error <= 5 deg" + tag, axis, 5.0, axis <= 5.0, "deg"));
      }
      const double ms = r["median_stereo_ms"].get<double>();
      targets.push_back(Target(name + " locating all flowers of a pair <= 15 ms (stereo stage)" + tag, ms, 15.0,
                               ms <= 15.0, "ms"));
      if (std::string(key) == "detector") {
        const double total = r["median_total_ms"].get<double>();
        targets.push_back(Target(name + " locating all flowers of a pair <= 15 ms (with 2D detection)" + tag, total,
                                 15.0, total <= 15.0, "ms"));
      }
    }
  }
  bar.Finish();
  out["targets"] = targets;
  out["axis_mode"] = a.axis_mode;
  out["guided_matching"] = !a.no_guided;
  out["stamens"] = a.stamens;
  out["part_hidden_rule"] = !a.centroid_epipolar;
  out["nearby_stamens"] = !a.no_nearby_stamens;
  out["patch_tie_break"] = !a.no_patch_tie_break;
  out["load_average"] = [] {
    std::ifstream in("/proc/loadavg");
    double load = -1.0;
    if (in) in >> load;
    return load;
  }();

  markdown += "## Targets\n\n| target | value | limit | met |\n| --- | --- | --- | --- |\n";
  for (const json& t : targets) {
    char line[400];
    std::snprintf(line, sizeof(line), "| %s | %.4g %s | %.4g | %s |\n", t["name"].get<std::string>().c_str(),
                  t["value"].is_null() ? std::nan("") : t["value"].get<double>(), t["unit"].get<std::string>().c_str(),
                  t["limit"].get<double>(), t["met"].get<bool>() ? "yes" : "**no**");
    markdown += line;
  }
  if (!a.report.empty()) {
    const fs::path dir(a.report);
    ChartStyle e;
    e.title = "mean |dz| against true depth";
    e.x_label = "pistil depth (mm)";
    e.y_label = "mean |dz| (mm)";
    e.reference_lines = {5.0, 10.0};
    e.reference_labels = {"chrysanthemum target 5 mm", "cantaloupe criterion 10 mm"};
    OrFail(kCommand, WriteImage(dir / "error_vs_distance.png", DrawLineChart(error_distance, e)));
    ChartStyle r;
    r.title = "success (cantaloupe) / matching (chrysanthemum) rate by depth";
    r.x_label = "pistil depth (mm)";
    r.y_label = "%";
    r.y_max = 105.0;
    r.reference_lines = {95.0};
    r.reference_labels = {"target 95 %"};
    OrFail(kCommand, WriteImage(dir / "success_per_depth.png", DrawLineChart(rate_distance, r)));
    if (!error_baseline.empty()) {
      ChartStyle b;
      b.title = "mean |dz| against baseline (true key points)";
      b.x_label = "baseline (mm)";
      b.y_label = "mean |dz| (mm)";
      OrFail(kCommand, WriteImage(dir / "error_vs_baseline.png", DrawLineChart(error_baseline, b)));
      markdown += "\n![error against baseline](error_vs_baseline.png)\n";
    }
    markdown += "\n![error against distance](error_vs_distance.png)\n\n![success per depth](success_per_depth.png)\n";
    OrFail(kCommand, EnsureDirectory(dir));
    std::ofstream md(dir / "report.md");
    md << markdown;
    if (!md) Fail(kCommand, MakeError(ErrorCode::kIoError, "cannot write '" + (dir / "report.md").string() + "'"));
  }
  if (!a.json_out.empty()) OrFail(kCommand, WriteJsonFile(a.json_out, out));
  for (const json& t : targets) {
    std::printf("%s %s: %.4g (limit %.4g %s)\n", t["met"].get<bool>() ? "MET " : "MISS", t["name"].get<std::string>().c_str(),
                t["value"].is_null() ? std::nan("") : t["value"].get<double>(), t["limit"].get<double>(),
                t["unit"].get<std::string>().c_str());
  }
  // The rates with both denominators: every flower both views see (the target's), and only
  // those the 2D stage found (how the papers count: over the flowers they located).
  for (const json& sp : out["species"]) {
    const bool binocular = sp["mode"] == "binocular";
    for (const char* key : {"detector", "truth_keypoints"}) {
      if (!sp.contains(key)) continue;
      const json& r = sp[key];
      const int good = binocular ? r["correct_matches"].get<int>() : r["successes"].get<int>();
      const double rate_detected = (binocular ? r["matching_rate_detected"] : r["success_rate_detected"]).get<double>();
      const int good_detected = static_cast<int>(std::lround(rate_detected * r["detected"].get<int>()));
      std::printf("%s (%s): %s %d / %d = %.1f %% of the flowers %s, %d / %d = %.1f %% of those detected%s\n",
                  sp["species"].get<std::string>().c_str(), std::string(key) == "detector" ? "detector" : "true key points",
                  binocular ? "matched" : "success", good, r["eligible"].get<int>(),
                  100.0 * (binocular ? r["matching_rate"] : r["success_rate"]).get<double>(),
                  binocular ? "both views see" : "with the pistil visible in both views", good_detected,
                  r["detected"].get<int>(), 100.0 * rate_detected, binocular ? " in both views" : "");
      if (binocular) {
        std::printf("  located by guided matching: %d; located though not found by both detectors: %d\n",
                    r["guided_matches"].get<int>(), r["located_undetected"].get<int>());
      }
    }
  }
}

}  // namespace

void RegisterBenchLocateCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchArgs>();
  auto* cmd = bench.add_subcommand("locate", "3D flower localisation on rendered view pairs against ground truth");
  cmd->add_option("--species", args->species, "cantaloupe, chrysanthemum or both")->capture_default_str();
  cmd->add_option("--scenes", args->scenes, "Rendered pairs per species")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the first scene")->capture_default_str();
  cmd->add_option("--keypoints", args->keypoints, "detector, truth or both")->capture_default_str();
  cmd->add_option("--cantaloupe-baseline", args->cantaloupe_baseline_mm, "Camera move between the two views, mm")
      ->capture_default_str();
  cmd->add_option("--chrysanthemum-baseline", args->chrysanthemum_baseline_mm, "Binocular baseline, mm")
      ->capture_default_str();
  cmd->add_option("--cantaloupe-sweep", args->cantaloupe_baselines, "Baselines (mm) of the cantaloupe sweep")
      ->capture_default_str();
  cmd->add_option("--chrysanthemum-sweep", args->chrysanthemum_baselines, "Baselines (mm) of the chrysanthemum sweep")
      ->capture_default_str();
  cmd->add_option("--sweep-scenes", args->sweep_scenes, "Scenes per sweep baseline")->capture_default_str();
  cmd->add_flag("--no-sweep", args->no_sweep, "Skip the baseline sweep");
  cmd->add_flag("--no-noise", args->no_noise, "Clean renders (no sensor noise or blur)");
  cmd->add_option("--threads", args->threads, "Render threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--coarse-window", args->coarse_window_px,
                  "Two-view and unmatched stamens: search +- this many px around the half-size disparity (0: the "
                  "whole working range)")
      ->capture_default_str();
  cmd->add_option("--two-view-run-in", args->two_view_run_in_px,
                  "Two-view: SGM run-in (px) around each flower ROI of the full-size passes (binocular: 16)")
      ->capture_default_str();
  cmd->add_option("--axis-mode", args->axis_mode,
                  "Growth axis: stereo (petal plane, ellipse without it), fused (petal plane and the detector's "
                  "monocular axis by their errors) or monocular")
      ->check(CLI::IsMember({"stereo", "fused", "monocular"}))
      ->capture_default_str();
  cmd->add_flag("--no-guided", args->no_guided,
                "Binocular: no guided matching of flowers one view's detector missed (as stereo-v3)");
  cmd->add_option("--stamens", args->stamens,
                  "Chrysanthemum stamens: yellowness or fcm (paper H's S-channel FCM, sessions 1-6)")
      ->check(CLI::IsMember({"yellowness", "fcm"}))
      ->capture_default_str();
  cmd->add_flag("--centroid-epipolar", args->centroid_epipolar,
                "Binocular: stamen centroids on the epipolar line only, without the part-hidden disc rule "
                "(as session 6)");
  cmd->add_flag("--no-nearby-stamens", args->no_nearby_stamens,
                "Binocular chrysanthemum: a detection without a stamen region does not take the yellow disc beside "
                "it (as session 7)");
  cmd->add_flag("--no-patch-tie-break", args->no_patch_tie_break,
                "Binocular: stamen centroids with two equally consistent partners stay ambiguous (as session 7)");
  cmd->add_option("--json", args->json_out, "Write the results as JSON here");
  cmd->add_option("--report", args->report, "Write report.md and the PNG plots into this folder");
  cmd->callback([args] { Run(*args); });
}

}  // namespace anthesis::cli
