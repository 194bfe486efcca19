// `anthesis bench segment-real --data DIR [--json OUT.json] [--tune] [--masks-out DIR]`:
// segmentation on real labelled photographs (../shared/data/flowers-real), scored on labelled
// pixels only (label 1 = flower, 0 = ignore, anything else = background): mean per-image pixel
// precision / recall / F1 per colour group and method, on the whole set and on two halves
// (even and odd rows) to see how well the fixed parameters carry over. --tune sweeps the
// `best` method's main parameters on one half and scores the choice on the other.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "vision/segmentation.h"
#include "vision/segmentation_metrics.h"

namespace anthesis::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct LabelledPhoto {
  std::string set;     // sub-folder
  std::string stem;
  std::string cls;     // flower class from index.csv
  std::string colour;  // colour column from index.csv
  std::string group;   // yellow, white or other
  fs::path image;
  fs::path labels;
};

// One evaluated configuration: a method with its options and the species it runs as.
struct Config {
  std::string name;
  vision::SegmentationOptions options;
  bool for_yellow = true;  // run on the yellow group (as cantaloupe)
  bool for_white = true;   // run on the white group (as chrysanthemum)
};

std::string GroupOf(const std::string& colour) {
  if (colour == "yellow") return "yellow";
  if (colour.rfind("white", 0) == 0) return "white";
  return "other";
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) fields.push_back(f);
  return fields;
}

fs::path FindWithStem(const fs::path& dir, const std::string& stem) {
  for (const char* ext : {".jpg", ".jpeg", ".png", ".JPG", ".bmp", ".tif"}) {
    const fs::path p = dir / (stem + ext);
    std::error_code ec;
    if (fs::exists(p, ec)) return p;
  }
  return {};
}

// Every sub-folder (or the folder itself) with an index.csv whose first column is the stem and
// whose header has a `colour` column; images in images/, label masks in masks/.
Expected<std::vector<LabelledPhoto>> FindPhotos(const fs::path& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    return MakeError(ErrorCode::kNotFound, "data folder '" + root.string() + "' does not exist");
  }
  std::vector<fs::path> sets;
  if (fs::exists(root / "index.csv", ec)) sets.push_back(root);
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    if (entry.is_directory() && fs::exists(entry.path() / "index.csv", ec)) sets.push_back(entry.path());
  }
  std::sort(sets.begin(), sets.end());
  std::vector<LabelledPhoto> photos;
  for (const auto& set : sets) {
    std::ifstream in(set / "index.csv");
    std::string line;
    if (!std::getline(in, line)) continue;
    const auto header = SplitCsv(line);
    int colour_col = -1;
    int class_col = -1;
    for (size_t i = 0; i < header.size(); ++i) {
      if (header[i].rfind("colour", 0) == 0) colour_col = static_cast<int>(i);
      if (header[i] == "class") class_col = static_cast<int>(i);
    }
    if (colour_col < 0) {
      return MakeError(ErrorCode::kParseError, "'" + (set / "index.csv").string() + "' has no colour column");
    }
    while (std::getline(in, line)) {
      const auto f = SplitCsv(line);
      if (f.size() <= static_cast<size_t>(colour_col)) continue;
      LabelledPhoto p;
      p.set = set.filename().string();
      p.stem = f[0];
      p.colour = f[colour_col];
      p.cls = class_col >= 0 && f.size() > static_cast<size_t>(class_col) ? f[class_col] : "";
      p.group = GroupOf(p.colour);
      p.image = FindWithStem(set / "images", p.stem);
      p.labels = FindWithStem(set / "masks", p.stem);
      if (p.image.empty() || p.labels.empty()) {
        return MakeError(ErrorCode::kNotFound, "no image or mask for '" + p.stem + "' in '" + set.string() + "'");
      }
      photos.push_back(std::move(p));
    }
  }
  if (photos.empty()) {
    return MakeError(ErrorCode::kNotFound, "no labelled photos (index.csv + images/ + masks/) under '" + root.string() + "'");
  }
  return photos;
}

vision::SegmentationOptions Method(vision::SegmentationMethod method) {
  vision::SegmentationOptions o;
  o.method = method;
  return o;
}

std::vector<Config> Configs() {
  std::vector<Config> configs;
  configs.push_back({"best", Method(vision::SegmentationMethod::kBest)});
  configs.push_back({"twolevel", Method(vision::SegmentationMethod::kTwoLevel)});
  Config twolevel_luma{"twolevel-luma", Method(vision::SegmentationMethod::kTwoLevel)};
  twolevel_luma.options.grey = vision::GreyTransform::kLuma;
  configs.push_back(twolevel_luma);
  configs.push_back({"otsu", Method(vision::SegmentationMethod::kOtsu)});
  configs.push_back({"fcm", Method(vision::SegmentationMethod::kFcm), false, true});
  return configs;
}

vision::Species SpeciesFor(const std::string& group) {
  return group == "white" ? vision::Species::kChrysanthemum : vision::Species::kCantaloupe;
}

struct Loaded {
  cv::Mat image;
  cv::Mat truth;
  cv::Mat ignore;
};

Expected<Loaded> Load(const LabelledPhoto& p) {
  auto image = ReadImage(p.image);
  if (!image.ok()) return image.error();
  auto labels = ReadImage(p.labels, ImageRead::kGray);
  if (!labels.ok()) return labels.error();
  if (labels->size() != image->size()) {
    return MakeError(ErrorCode::kInvalidArgument, "mask of '" + p.stem + "' differs in size from its image");
  }
  return Loaded{*image, *labels == 1, *labels == 0};
}

// Scores of one configuration on one photo (as the species of its group). "other" photos run
// as both species, reported under "other-as-cantaloupe" / "other-as-chrysanthemum".
Expected<vision::PixelScores> Score(const Loaded& photo, vision::Species species, const vision::SegmentationOptions& o,
                                    cv::Mat* mask_out = nullptr) {
  auto seg = vision::SegmentFlowers(photo.image, species, o);
  if (!seg.ok()) return seg.error();
  if (mask_out != nullptr) *mask_out = seg->mask;
  return vision::ScoreMask(seg->mask, photo.truth, photo.ignore);
}

json ScoresJson(const vision::PixelScores& s) {
  return {{"precision", s.precision}, {"recall", s.recall}, {"f1", s.f1}};
}

// group -> method -> per-image scores, for one subset of photo indices.
using Table = std::map<std::string, std::map<std::string, std::vector<vision::PixelScores>>>;

json TableJson(const Table& table) {
  json j = json::object();
  for (const auto& [group, methods] : table) {
    json g = json::object();
    size_t count = 0;
    for (const auto& [method, scores] : methods) {
      g[method] = ScoresJson(vision::MeanScores(scores));
      count = std::max(count, scores.size());
    }
    // White flowers and the "other" photos run as chrysanthemum are scored with that species.
    const bool chrysanthemum = group == "white" || group == "other-as-chrysanthemum";
    j[group] = {{"count", count}, {"species", chrysanthemum ? "chrysanthemum" : "cantaloupe"}, {"methods", g}};
  }
  return j;
}

double MeanF1(const Table& t, const std::string& group, const std::string& method) {
  const auto g = t.find(group);
  if (g == t.end()) return 0.0;
  const auto m = g->second.find(method);
  return m == g->second.end() ? 0.0 : vision::MeanScores(m->second).f1;
}

// The tuning grid: the best method's parameters most likely to be over-fitted.
struct TuneSetting {
  int centre_min_yellowness;
  double hole_close_fraction;
  int close_radius_px;
};

std::vector<TuneSetting> TuneGrid() {
  std::vector<TuneSetting> grid;
  for (int c : {40, 60, 80}) {
    for (double h : {0.0, 0.015, 0.03, 0.05}) {
      for (int r : {1, 2, 4}) grid.push_back({c, h, r});
    }
  }
  return grid;
}

vision::SegmentationOptions BestWith(const TuneSetting& s) {
  vision::SegmentationOptions o;
  o.best.centre_min_yellowness = s.centre_min_yellowness;
  o.best.hole_close_fraction = s.hole_close_fraction;
  o.cleanup.close_radius_px = s.close_radius_px;
  return o;
}

json SettingJson(const TuneSetting& s) {
  return {{"centre_min_yellowness", s.centre_min_yellowness},
          {"hole_close_fraction", s.hole_close_fraction},
          {"close_radius_px", s.close_radius_px}};
}

struct BenchArgs {
  std::string data;
  std::string json_out;
  std::string masks_out;
  bool tune = false;
};

void RunBench(const BenchArgs& args) {
  const std::string cmd = "bench segment-real";
  const auto photos = OrFail(cmd, FindPhotos(args.data));
  const auto configs = Configs();
  if (!args.masks_out.empty()) OrFail(cmd, EnsureDirectory(args.masks_out));
  std::vector<Loaded> loaded;
  for (const auto& p : photos) loaded.push_back(OrFail(cmd, Load(p)));

  Table all;
  Table halves[2];
  json per_image = json::array();
  ProgressBar bar("segment-real");
  for (size_t i = 0; i < photos.size(); ++i) {
    const auto& p = photos[i];
    bar.Update(static_cast<double>(i) / photos.size(), p.stem);
    json scores = json::object();
    const std::vector<std::pair<std::string, vision::Species>> runs =
        p.group == "other"
            ? std::vector<std::pair<std::string, vision::Species>>{{"other-as-cantaloupe", vision::Species::kCantaloupe},
                                                                   {"other-as-chrysanthemum", vision::Species::kChrysanthemum}}
            : std::vector<std::pair<std::string, vision::Species>>{{p.group, SpeciesFor(p.group)}};
    for (const auto& [group, species] : runs) {
      for (const auto& c : configs) {
        if ((p.group == "yellow" && !c.for_yellow) || (p.group == "white" && !c.for_white)) continue;
        cv::Mat mask;
        const auto s = Score(loaded[i], species, c.options, args.masks_out.empty() ? nullptr : &mask);
        if (!s.ok()) {
          Fail(cmd, MakeError(s.error().code, p.stem + ": " + s.error().message));
        }
        all[group][c.name].push_back(*s);
        halves[i % 2][group][c.name].push_back(*s);
        scores[group == p.group ? c.name : group + ":" + c.name] = ScoresJson(*s);
        if (!mask.empty() && c.name == "best" && group == runs.front().first) {
          OrFail(cmd, WriteImage(fs::path(args.masks_out) / (p.stem + "-best.png"), mask));
        }
      }
    }
    per_image.push_back({{"set", p.set}, {"stem", p.stem}, {"class", p.cls}, {"colour", p.colour}, {"group", p.group},
                         {"width", loaded[i].image.cols}, {"height", loaded[i].image.rows}, {"scores", scores}});
  }

  json tuning = nullptr;
  if (args.tune) {
    // Choose the grid point with the best mean F1 over yellow + white on one half; score it on
    // the other half, beside that half's own best grid point and the shipped defaults.
    const auto grid = TuneGrid();
    std::vector<std::array<double, 2>> f1(grid.size(), {0.0, 0.0});
    std::array<int, 2> counts{0, 0};
    for (size_t i = 0; i < photos.size(); ++i) {
      if (photos[i].group == "other") continue;
      ++counts[i % 2];
      for (size_t g = 0; g < grid.size(); ++g) {
        bar.Update(0.5 + 0.5 * (static_cast<double>(i) / photos.size()), "tuning " + photos[i].stem);
        const auto s = Score(loaded[i], SpeciesFor(photos[i].group), BestWith(grid[g]));
        if (s.ok()) f1[g][i % 2] += s->f1;
      }
    }
    json folds = json::array();
    for (int tune_half = 0; tune_half < 2; ++tune_half) {
      const int check_half = 1 - tune_half;
      size_t chosen = 0;
      size_t oracle = 0;
      for (size_t g = 1; g < grid.size(); ++g) {
        if (f1[g][tune_half] > f1[chosen][tune_half]) chosen = g;
        if (f1[g][check_half] > f1[oracle][check_half]) oracle = g;
      }
      folds.push_back({{"tuned_on", tune_half == 0 ? "A" : "B"},
                       {"checked_on", check_half == 0 ? "A" : "B"},
                       {"chosen", SettingJson(grid[chosen])},
                       {"f1_on_tuning_half", f1[chosen][tune_half] / counts[tune_half]},
                       {"f1_on_check_half", f1[chosen][check_half] / counts[check_half]},
                       {"best_possible_on_check_half", f1[oracle][check_half] / counts[check_half]}});
    }
    tuning = {{"grid_size", grid.size()}, {"folds", folds}};
  }
  bar.Finish();

  const double yellow_best = MeanF1(all, "yellow", "best");
  const double white_best = MeanF1(all, "white", "best");
  const double yellow_otsu = MeanF1(all, "yellow", "otsu");
  const double white_otsu = MeanF1(all, "white", "otsu");
  std::vector<vision::PixelScores> target_best;
  std::vector<vision::PixelScores> target_otsu;
  for (const char* g : {"yellow", "white"}) {
    if (!all.count(g)) continue;
    target_best.insert(target_best.end(), all[g]["best"].begin(), all[g]["best"].end());
    target_otsu.insert(target_otsu.end(), all[g]["otsu"].begin(), all[g]["otsu"].end());
  }
  const double both_best = vision::MeanScores(target_best).f1;
  const double both_otsu = vision::MeanScores(target_otsu).f1;
  const bool passed = yellow_best >= 0.85 && white_best >= 0.85 && both_best - both_otsu >= 0.05;
  json j = {
      {"data", args.data},
      {"images", photos.size()},
      {"scoring", "mean per-image pixel precision/recall/F1 over labelled pixels (label 1 = flower, 0 = ignored, other = background)"},
      {"groups", TableJson(all)},
      {"halves", {{"A", TableJson(halves[0])}, {"B", TableJson(halves[1])}}},
      {"targets",
       {{"yellow_best_f1", yellow_best},
        {"white_best_f1", white_best},
        {"yellow_and_white_best_f1", both_best},
        {"yellow_and_white_otsu_f1", both_otsu},
        {"best_minus_otsu", both_best - both_otsu},
        {"yellow_best_minus_otsu", yellow_best - yellow_otsu},
        {"white_best_minus_otsu", white_best - white_otsu},
        {"passed", passed}}},
      {"tuning", tuning},
      {"per_image", per_image},
  };
  if (!args.json_out.empty()) OrFail(cmd, WriteJsonFile(args.json_out, j));

  std::printf("%-24s %5s  %-28s %-28s %-28s %-28s\n", "group", "n", "best P/R/F1", "twolevel P/R/F1",
              "twolevel-luma P/R/F1", "otsu P/R/F1");
  for (const auto& [group, methods] : all) {
    std::printf("%-24s %5zu ", group.c_str(), methods.begin()->second.size());
    for (const char* m : {"best", "twolevel", "twolevel-luma", "otsu"}) {
      const auto it = methods.find(m);
      if (it == methods.end()) continue;
      const auto s = vision::MeanScores(it->second);
      std::printf(" %.3f/%.3f/%.3f%10s", s.precision, s.recall, s.f1, "");
    }
    std::printf("\n");
  }
  std::printf("halves (F1 of best): A yellow %.3f white %.3f | B yellow %.3f white %.3f\n",
              MeanF1(halves[0], "yellow", "best"), MeanF1(halves[0], "white", "best"),
              MeanF1(halves[1], "yellow", "best"), MeanF1(halves[1], "white", "best"));
  std::printf("targets: yellow best %.3f (>= 0.85), white best %.3f (>= 0.85), best - otsu %.3f (>= 0.05): %s\n",
              yellow_best, white_best, both_best - both_otsu, passed ? "passed" : "NOT MET");
  if (!tuning.is_null()) {
    for (const auto& f : tuning["folds"]) {
      std::printf("tuned on %s: F1 %.3f there, %.3f on %s (that half's own best: %.3f)\n",
                  f["tuned_on"].get<std::string>().c_str(), f["f1_on_tuning_half"].get<double>(),
                  f["f1_on_check_half"].get<double>(), f["checked_on"].get<std::string>().c_str(),
                  f["best_possible_on_check_half"].get<double>());
    }
  }
  if (!args.json_out.empty()) std::printf("report written to %s\n", args.json_out.c_str());
}

}  // namespace

void RegisterBenchSegmentRealCommand(CLI::App& bench) {
  auto args = std::make_shared<BenchArgs>();
  auto* cmd = bench.add_subcommand("segment-real", "Segmentation against labelled real photographs (pixel P/R/F1)");
  cmd->add_option("--data", args->data, "Folder of labelled photos (e.g. ../shared/data/flowers-real)")->required();
  cmd->add_option("--json", args->json_out, "Write the full report as JSON (docs/json/bench-segment-real.md)");
  cmd->add_option("--masks-out", args->masks_out, "Write every photo's best mask here");
  cmd->add_flag("--tune", args->tune, "Also sweep best's parameters on one half and check them on the other");
  cmd->callback([args] { RunBench(*args); });
}

}  // namespace anthesis::cli
