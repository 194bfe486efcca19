// `anthesis bench stereo --data DIR --json OUT.json`: our census and SGM disparity against
// OpenCV's StereoBM and StereoSGBM on the same pairs in the same run: bad-1 / bad-2 (invalid
// counts as bad), density, errors and median time per pair, plus speed at 640x480 with 64
// disparities, and the targets. Fields: docs/json/bench-stereo.md.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/opencv_stereo.h"
#include "gui/cli/stereo_chart.h"
#include "gui/cli/stereo_dataset.h"
#include "vision/disparity.h"
#include "vision/disparity_metrics.h"
#include "vision/disparity_visual.h"

namespace anthesis::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kCommand = "bench stereo";

struct BenchArgs {
  std::string data;
  std::string json_out;
  std::string images;
  int repeat = 7;
  bool tune_opencv = false;
  bool no_speed = false;
};

// A timed closure producing a disparity map (CV_32FC1 px, +inf invalid) from prepared inputs.
using Runner = std::function<Expected<cv::Mat>()>;

struct Method {
  std::string id;
  std::string label;
  json parameters;
  // Prepares a runner for one pair (BGR images) and a search range of num_disparities.
  std::function<Expected<Runner>(const cv::Mat& left, const cv::Mat& right, int num_disparities)> make;
};

cv::Mat Grey(const cv::Mat& bgr) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

json OptionsJson(const vision::DisparityOptions& o) {
  json j = {{"method", vision::DisparityMethodName(o.method)},
            {"census_window", {o.census_width, o.census_height}},
            {"subpixel", vision::SubpixelFitName(o.subpixel)},
            {"left_right_check", o.left_right_check},
            {"left_right_tolerance", o.left_right_tolerance},
            {"median_filter", o.median_filter},
            {"fill_invalid", o.fill_invalid},
            {"threads", o.threads}};
  if (o.method == vision::DisparityMethod::kCensus) {
    j["aggregation_window"] = o.aggregation_window;
  } else {
    j["sgm_paths"] = o.sgm_paths;
    j["sgm_p1"] = o.sgm_p1;
    j["sgm_p2"] = o.sgm_p2;
    j["sgm_p2_intensity_scale"] = o.sgm_p2_intensity_scale;
    j["sgm_subpixel_window"] = o.sgm_subpixel_window;
  }
  return j;
}

Method Ours(const std::string& id, const std::string& label, const vision::DisparityOptions& options) {
  Method m{id, label, OptionsJson(options), {}};
  m.make = [options](const cv::Mat& left, const cv::Mat& right, int num_disparities) -> Expected<Runner> {
    vision::DisparityOptions o = options;
    o.max_disparity = num_disparities - 1;
    auto matcher = vision::StereoMatcher::Create(o);
    if (!matcher.ok()) return matcher.error();
    auto shared = std::make_shared<vision::StereoMatcher>(std::move(*matcher));
    const cv::Mat gl = Grey(left);
    const cv::Mat gr = Grey(right);
    return Runner([shared, gl, gr]() -> Expected<cv::Mat> {
      auto r = shared->Compute(gl, gr);
      if (!r.ok()) return r.error();
      return r->disparity;
    });
  };
  return m;
}

Method OpenCv(const std::string& id, const std::string& label, json parameters,
              std::function<OpenCvStereo(int)> create) {
  Method m{id, label, std::move(parameters), {}};
  m.make = [create](const cv::Mat& left, const cv::Mat& right, int num_disparities) -> Expected<Runner> {
    auto stereo = std::make_shared<OpenCvStereo>(create(num_disparities));
    const cv::Mat pl = stereo->Prepare(left);
    const cv::Mat pr = stereo->Prepare(right);
    return Runner([stereo, pl, pr] { return stereo->ComputePrepared(pl, pr); });
  };
  return m;
}

int SearchRange(int max_disparity) { return (max_disparity + 1 + 15) / 16 * 16; }

// Mean bad-2 of a parameter set over the scenes (lower is better).
template <typename Params>
double MeanBad2(const std::vector<LoadedStereoScene>& scenes, const Params& params,
                const std::function<OpenCvStereo(const Params&, int)>& create) {
  double sum = 0.0;
  for (const LoadedStereoScene& s : scenes) {
    OpenCvStereo stereo = create(params, SearchRange(s.scene.max_disparity));
    auto d = stereo.Compute(s.left, s.right);
    if (!d.ok()) return 1e9;
    auto score = vision::ScoreDisparity(*d, s.ground_truth);
    if (!score.ok()) return 1e9;
    sum += score->bad2;
  }
  return sum / static_cast<double>(scenes.size());
}

struct Tuned {
  BmParams bm;
  SgbmParams sgbm;
  double bm_bad2 = 0.0;
  double sgbm_bad2 = 0.0;
  size_t bm_candidates = 0;
  size_t sgbm_candidates = 0;
};

Tuned TuneOpenCv(const std::vector<LoadedStereoScene>& scenes) {
  Tuned t;
  const std::function<OpenCvStereo(const BmParams&, int)> bm = [](const BmParams& p, int n) {
    return OpenCvStereo::Bm(p, n);
  };
  const std::function<OpenCvStereo(const SgbmParams&, int)> sgbm = [](const SgbmParams& p, int n) {
    return OpenCvStereo::Sgbm(p, n);
  };
  std::vector<SgbmParams> sgbm_grid = SgbmTuningGrid();
  const std::vector<BmParams> bm_grid = BmTuningGrid();
  ProgressBar bar("tuning OpenCV");
  const double total = static_cast<double>(bm_grid.size() + sgbm_grid.size() + 3);
  double done = 0;
  // Keeps the candidate with the lowest mean bad-2.
  auto search = [&](const auto& grid, const auto& create, auto& best, double& best_bad2, const char* stage) {
    for (const auto& p : grid) {
      const double v = MeanBad2(scenes, p, create);
      if (v < best_bad2) {
        best_bad2 = v;
        best = p;
      }
      bar.Update(++done / total, stage);
    }
  };
  t.bm_bad2 = 1e9;
  search(bm_grid, bm, t.bm, t.bm_bad2, "StereoBM");
  t.sgbm_bad2 = 1e9;
  search(sgbm_grid, sgbm, t.sgbm, t.sgbm_bad2, "StereoSGBM");
  // Then the other path modes with the best parameters.
  std::vector<SgbmParams> modes;
  for (int mode : {cv::StereoSGBM::MODE_HH, cv::StereoSGBM::MODE_SGBM_3WAY, cv::StereoSGBM::MODE_HH4}) {
    modes.push_back(t.sgbm);
    modes.back().mode = mode;
  }
  search(modes, sgbm, t.sgbm, t.sgbm_bad2, "StereoSGBM modes");
  t.bm_candidates = bm_grid.size();
  t.sgbm_candidates = sgbm_grid.size() + 3;
  return t;
}

// The defaults: the best of the tuning grids on Middlebury tsukuba + venus (mean bad-2), found
// with `anthesis bench stereo --data ../shared/data/middlebury --tune-opencv`.
BmParams DefaultBm() {
  BmParams p;
  p.block_size = 11;
  p.prefilter_cap = 31;
  p.texture_threshold = 0;
  p.uniqueness_ratio = 0;
  p.speckle_window = 0;
  p.disp12_max_diff = -1;
  return p;
}
SgbmParams DefaultSgbm() {
  SgbmParams p;
  p.block_size = 1;
  p.p1_factor = 4;
  p.p2_factor = 16;
  p.prefilter_cap = 63;
  p.uniqueness_ratio = 0;
  p.speckle_window = 0;
  p.disp12_max_diff = -1;
  p.mode = cv::StereoSGBM::MODE_HH;
  p.colour = false;
  return p;
}

struct Timing {
  std::vector<double> samples_ms;  // wall time of each timed round, in round order
};

// Runs every runner once untimed (its output is returned), then `repeat` timed rounds with the
// methods interleaved, so a change in machine load touches them all alike.
Expected<std::vector<cv::Mat>> TimeRunners(std::vector<Runner>& runners, int repeat, std::vector<Timing>& timings) {
  std::vector<cv::Mat> outputs;
  for (Runner& r : runners) {
    auto d = r();
    if (!d.ok()) return d.error();
    outputs.push_back(*d);
  }
  timings.assign(runners.size(), Timing{});
  for (int k = 0; k < repeat; ++k) {
    for (size_t i = 0; i < runners.size(); ++i) {
      Stopwatch watch;
      auto d = runners[i]();
      timings[i].samples_ms.push_back(watch.ElapsedMs());
      if (!d.ok()) return d.error();
    }
  }
  return outputs;
}

// The machine's 1-minute load average when the run started (timings on a shared machine
// depend on it); -1 when unknown.
double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double load = -1.0;
  if (in) in >> load;
  return load;
}

json Target(const std::string& name, double value, double limit, bool met, const std::string& unit) {
  return {{"name", name}, {"value", value}, {"limit", limit}, {"met", met}, {"unit", unit}};
}

void Run(const BenchArgs& a) {
  if (a.repeat < 1) Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--repeat must be >= 1"));
  const auto found = OrFail(kCommand, DiscoverStereoScenes(a.data));
  std::vector<LoadedStereoScene> scenes;
  for (const StereoScene& s : found) scenes.push_back(OrFail(kCommand, LoadStereoScene(s)));

  Tuned tuned;
  tuned.bm = DefaultBm();
  tuned.sgbm = DefaultSgbm();
  if (a.tune_opencv) tuned = TuneOpenCv(scenes);

  vision::DisparityOptions sgm;
  sgm.method = vision::DisparityMethod::kSgm;
  sgm.fill_invalid = true;
  vision::DisparityOptions sgm_raw;
  sgm_raw.method = vision::DisparityMethod::kSgm;
  vision::DisparityOptions sgm4 = sgm;
  sgm4.sgm_paths = 4;
  vision::DisparityOptions census;
  census.method = vision::DisparityMethod::kCensus;
  std::vector<Method> methods = {
      Ours("paper-census", "census WTA as published (paper C)", vision::DisparityOptions::PaperCensus(1)),
      Ours("census", "census 9x7 + 5x5 box, subpixel, LR check", census),
      Ours("sgm", "census SGM 8 paths, LR check, filled", sgm),
      Ours("sgm-raw", "census SGM 8 paths, LR check, invalid kept", sgm_raw),
      Ours("sgm4", "census SGM 4 paths, LR check, filled", sgm4),
      OpenCv("opencv-bm", "OpenCV StereoBM (tuned)", ToJson(tuned.bm),
             [bm = tuned.bm](int n) { return OpenCvStereo::Bm(bm, n); }),
      OpenCv("opencv-sgbm", "OpenCV StereoSGBM (tuned)", ToJson(tuned.sgbm),
             [p = tuned.sgbm](int n) { return OpenCvStereo::Sgbm(p, n); }),
  };
  if (tuned.sgbm.mode != cv::StereoSGBM::MODE_SGBM_3WAY) {
    SgbmParams fast = tuned.sgbm;
    fast.mode = cv::StereoSGBM::MODE_SGBM_3WAY;
    methods.push_back(OpenCv("opencv-sgbm-3way", "OpenCV StereoSGBM 3-way (parallel)", ToJson(fast),
                             [fast](int n) { return OpenCvStereo::Sgbm(fast, n); }));
  }
  auto index_of = [&](const std::string& id) {
    for (size_t i = 0; i < methods.size(); ++i) {
      if (methods[i].id == id) return static_cast<int>(i);
    }
    return -1;
  };

  json out;
  out["data"] = fs::absolute(a.data).string();
  out["repeat"] = a.repeat;
  out["threads"] = cv::getNumThreads();
  out["hardware_threads"] = static_cast<int>(std::thread::hardware_concurrency());
  out["load_average"] = LoadAverage();
  out["opencv_tuned_here"] = a.tune_opencv;
  if (a.tune_opencv) {
    out["opencv_tuning"] = {{"bm_candidates", tuned.bm_candidates},
                            {"sgbm_candidates", tuned.sgbm_candidates},
                            {"bm_mean_bad2", tuned.bm_bad2},
                            {"sgbm_mean_bad2", tuned.sgbm_bad2}};
  }
  out["methods"] = json::array();
  for (const Method& m : methods) out["methods"].push_back({{"id", m.id}, {"label", m.label}, {"parameters", m.parameters}});
  out["scenes"] = json::array();
  json targets = json::array();

  ProgressBar bar("bench stereo");
  std::vector<BarGroup> bad2_groups;
  std::vector<BarGroup> time_groups;
  const int sgm_i = index_of("sgm");
  const int sgbm_i = index_of("opencv-sgbm");
  for (size_t s = 0; s < scenes.size(); ++s) {
    const LoadedStereoScene& scene = scenes[s];
    bar.Update(static_cast<double>(s) / (scenes.size() + 1), scene.scene.name);
    const int n = SearchRange(scene.scene.max_disparity);
    if (n >= scene.left.cols) {
      Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "scene '" + scene.scene.name + "' is narrower than its disparity range"));
    }
    std::vector<Runner> runners;
    for (const Method& m : methods) runners.push_back(OrFail(kCommand, m.make(scene.left, scene.right, n)));
    std::vector<Timing> timings;
    const std::vector<cv::Mat> maps = OrFail(kCommand, TimeRunners(runners, a.repeat, timings));

    json js = {{"name", scene.scene.name},
               {"left", scene.scene.left.string()},
               {"right", scene.scene.right.string()},
               {"ground_truth", scene.scene.ground_truth.string()},
               {"width", scene.left.cols},
               {"height", scene.left.rows},
               {"gt_scale", scene.scene.gt_scale},
               {"gt_scale_source", scene.scene.gt_scale_source},
               {"max_disparity", scene.scene.max_disparity},
               {"max_disparity_source", scene.scene.max_disparity_source},
               {"num_disparities", n},
               {"results", json::array()}};
    cv::Mat interior(scene.left.size(), CV_8UC1, cv::Scalar(0));
    interior.colRange(n, scene.left.cols).setTo(255);
    BarGroup bad2_group{scene.scene.name, {}};
    BarGroup time_group{scene.scene.name, {}};
    std::vector<double> bad2(methods.size());
    std::vector<double> median(methods.size());
    for (size_t i = 0; i < methods.size(); ++i) {
      const auto score = OrFail(kCommand, vision::ScoreDisparity(maps[i], scene.ground_truth));
      const auto inner = OrFail(kCommand, vision::ScoreDisparity(maps[i], scene.ground_truth, interior));
      bad2[i] = score.bad2;
      median[i] = Median(timings[i].samples_ms);
      js["results"].push_back({{"method", methods[i].id},
                               {"bad1", score.bad1},
                               {"bad2", score.bad2},
                               {"bad2_interior", inner.bad2},
                               {"density", score.density},
                               {"mean_abs_error_px", score.mean_abs_error_px},
                               {"rms_error_px", score.rms_error_px},
                               {"scored_pixels", score.scored_pixels},
                               {"median_ms", median[i]},
                               {"min_ms", *std::min_element(timings[i].samples_ms.begin(), timings[i].samples_ms.end())},
                               {"rounds_ms", timings[i].samples_ms}});
      bad2_group.values.push_back(100.0 * score.bad2);
      time_group.values.push_back(median[i]);
      if (!a.images.empty()) {
        const fs::path dir(a.images);
        OrFail(kCommand, WriteImage(dir / (scene.scene.name + "_" + methods[i].id + "_disparity.png"),
                                    vision::ColorizeDisparity(maps[i], static_cast<float>(n - 1))));
        OrFail(kCommand, WriteImage(dir / (scene.scene.name + "_" + methods[i].id + "_errors.png"),
                                    vision::DisparityErrorMap(maps[i], scene.ground_truth)));
      }
    }
    if (!a.images.empty()) {
      OrFail(kCommand, WriteImage(fs::path(a.images) / (scene.scene.name + "_truth.png"),
                                  vision::ColorizeDisparity(scene.ground_truth, static_cast<float>(n - 1))));
    }
    bad2_groups.push_back(bad2_group);
    time_groups.push_back(time_group);
    targets.push_back(Target("sgm bad-2 <= StereoSGBM bad-2 on " + scene.scene.name, bad2[sgm_i], bad2[sgbm_i],
                             bad2[sgm_i] <= bad2[sgbm_i], "share"));
    const double speedup = median[sgbm_i] / median[sgm_i];
    targets.push_back(Target("sgm >= 2x faster than StereoSGBM on " + scene.scene.name, speedup, 2.0,
                             speedup >= 2.0, "ratio"));
    out["scenes"].push_back(js);
  }

  if (!a.no_speed) {
    // Speed at 640x480 with 64 disparities on the first pair, resized.
    bar.Update(static_cast<double>(scenes.size()) / (scenes.size() + 1), "640x480");
    cv::Mat left;
    cv::Mat right;
    cv::resize(scenes.front().left, left, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
    cv::resize(scenes.front().right, right, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
    std::vector<Runner> runners;
    for (const Method& m : methods) runners.push_back(OrFail(kCommand, m.make(left, right, 64)));
    std::vector<Timing> timings;
    OrFail(kCommand, TimeRunners(runners, a.repeat, timings));
    json speed = {{"source", scenes.front().scene.name}, {"width", 640}, {"height", 480}, {"num_disparities", 64},
                  {"results", json::array()}};
    std::vector<double> median(methods.size());
    for (size_t i = 0; i < methods.size(); ++i) {
      median[i] = Median(timings[i].samples_ms);
      speed["results"].push_back({{"method", methods[i].id},
                                  {"median_ms", median[i]},
                                  {"min_ms", *std::min_element(timings[i].samples_ms.begin(), timings[i].samples_ms.end())},
                                  {"rounds_ms", timings[i].samples_ms}});
    }
    out["speed_640x480"] = speed;
    const int census_i = index_of("census");
    const int bm_i = index_of("opencv-bm");
    targets.push_back(Target("census faster than StereoBM at 640x480x64", median[census_i], median[bm_i],
                             median[census_i] < median[bm_i], "ms"));
    targets.push_back(Target("census <= 8 ms at 640x480x64", median[census_i], 8.0, median[census_i] <= 8.0, "ms"));
    const double speedup = median[sgbm_i] / median[sgm_i];
    targets.push_back(Target("sgm >= 2x faster than StereoSGBM at 640x480x64", speedup, 2.0, speedup >= 2.0, "ratio"));
    time_groups.push_back(BarGroup{"640x480x64", median});
  }
  bar.Finish();
  out["targets"] = targets;

  if (!a.images.empty()) {
    std::vector<std::string> labels;
    for (const Method& m : methods) labels.push_back(m.id);
    ChartStyle bad2_style;
    bad2_style.title = "bad-2 (|d - gt| > 2 px or invalid), lower is better";
    bad2_style.y_label = "bad-2 %";
    OrFail(kCommand, WriteImage(fs::path(a.images) / "bad2.png", DrawBarChart(labels, bad2_groups, bad2_style)));
    ChartStyle time_style;
    time_style.title = "median time per pair (" + std::to_string(cv::getNumThreads()) + " threads)";
    time_style.y_label = "ms";
    OrFail(kCommand, WriteImage(fs::path(a.images) / "time.png", DrawBarChart(labels, time_groups, time_style)));
  }
  if (!a.json_out.empty()) OrFail(kCommand, WriteJsonFile(a.json_out, out));

  // The table a person reads.
  for (const json& s : out["scenes"]) {
    std::printf("%s (%dx%d, disparities 0..%d)\n", s["name"].get<std::string>().c_str(), s["width"].get<int>(),
                s["height"].get<int>(), s["num_disparities"].get<int>() - 1);
    std::printf("  %-18s %8s %8s %8s %10s\n", "method", "bad-1 %", "bad-2 %", "dense %", "median ms");
    for (const json& r : s["results"]) {
      std::printf("  %-18s %8.2f %8.2f %8.1f %10.2f\n", r["method"].get<std::string>().c_str(),
                  100.0 * r["bad1"].get<double>(), 100.0 * r["bad2"].get<double>(), 100.0 * r["density"].get<double>(),
                  r["median_ms"].get<double>());
    }
  }
  if (out.contains("speed_640x480")) {
    std::printf("640x480, 64 disparities (median ms):");
    for (const json& r : out["speed_640x480"]["results"]) {
      std::printf(" %s %.2f", r["method"].get<std::string>().c_str(), r["median_ms"].get<double>());
    }
    std::printf("\n");
  }
  for (const json& t : targets) {
    std::printf("%s %s: %.4g (limit %.4g %s)\n", t["met"].get<bool>() ? "MET " : "MISS", t["name"].get<std::string>().c_str(),
                t["value"].get<double>(), t["limit"].get<double>(), t["unit"].get<std::string>().c_str());
  }
}

}  // namespace

void RegisterBenchStereoCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchArgs>();
  auto* cmd = bench.add_subcommand("stereo", "Disparity accuracy and speed against ground truth, vs OpenCV BM/SGBM");
  cmd->add_option("--data", args->data, "Folder of stereo scenes (Middlebury layout or pair.json)")->required();
  cmd->add_option("--json", args->json_out, "Write the results as JSON here");
  cmd->add_option("--images", args->images, "Write disparity/error pictures and charts (PNG) here");
  cmd->add_option("--repeat", args->repeat, "Timed runs per method and pair")->capture_default_str();
  cmd->add_flag("--tune-opencv", args->tune_opencv, "Grid-search StereoBM/SGBM parameters on this data first");
  cmd->add_flag("--no-speed", args->no_speed, "Skip the 640x480 speed comparison");
  cmd->callback([args] { Run(*args); });
}

}  // namespace anthesis::cli
