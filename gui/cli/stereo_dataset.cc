#include "gui/cli/stereo_dataset.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <regex>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calibration/base/timing.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/pfm_io.h"
#include "vision/disparity.h"

namespace anthesis::cli {

namespace fs = std::filesystem;

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

struct Candidates {
  std::map<int, fs::path> numbered;  // im<N> / view<N>
  std::optional<fs::path> left_named;
  std::optional<fs::path> right_named;
  std::map<int, std::vector<fs::path>> disp_numbered;  // disp<N>[GT]
  std::vector<fs::path> disp_other;                   // gt.*, disp.*, disp0GT.pfm
};

Candidates Scan(const fs::path& folder) {
  static const std::regex kImage(R"((im|view)(\d+)\.(png|ppm|pgm|jpg|jpeg|bmp|tif|tiff))");
  static const std::regex kNamed(R"((left|right)\.(png|ppm|pgm|jpg|jpeg|bmp|tif|tiff))");
  static const std::regex kDisp(R"(disp(\d+)(gt)?\.(pfm|pgm|png))");
  static const std::regex kGtOther(R"((gt|disp|dispgt|disp_gt|left_gt)\.(pfm|pgm|png))");
  Candidates c;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string name = Lower(entry.path().filename().string());
    std::smatch m;
    if (std::regex_match(name, m, kImage)) {
      c.numbered[std::stoi(m[2])] = entry.path();
    } else if (std::regex_match(name, m, kNamed)) {
      (m[1] == "left" ? c.left_named : c.right_named) = entry.path();
    } else if (std::regex_match(name, m, kDisp)) {
      c.disp_numbered[std::stoi(m[1])].push_back(entry.path());
    } else if (std::regex_match(name, m, kGtOther)) {
      c.disp_other.push_back(entry.path());
    }
  }
  return c;
}

// PFM before PGM before PNG, so Middlebury's float ground truth wins over previews.
fs::path PreferFloat(std::vector<fs::path> files) {
  auto rank = [](const fs::path& p) {
    const std::string e = Lower(p.extension().string());
    return e == ".pfm" ? 0 : e == ".pgm" ? 1 : 2;
  };
  std::sort(files.begin(), files.end(), [&](const fs::path& a, const fs::path& b) { return rank(a) < rank(b); });
  return files.front();
}

std::optional<int> CalibNdisp(const fs::path& folder) {
  std::ifstream in(folder / "calib.txt");
  if (!in) return std::nullopt;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("ndisp=", 0) == 0) {
      try {
        return std::stoi(line.substr(6));
      } catch (const std::exception&) {
        return std::nullopt;
      }
    }
  }
  return std::nullopt;
}

Expected<std::optional<StereoScene>> FromManifest(const fs::path& folder) {
  const fs::path manifest = folder / "pair.json";
  std::error_code ec;
  if (!fs::exists(manifest, ec)) return std::optional<StereoScene>();
  auto json = ReadJsonFile(manifest);
  if (!json.ok()) return json.error();
  StereoScene scene;
  scene.name = folder.filename().string();
  try {
    scene.left = folder / json->at("left").get<std::string>();
    scene.right = folder / json->at("right").get<std::string>();
    scene.ground_truth = folder / json->at("ground_truth").get<std::string>();
    if (json->contains("gt_scale")) {
      scene.gt_scale = json->at("gt_scale").get<double>();
      if (!(scene.gt_scale > 0.0)) throw std::invalid_argument("gt_scale must be > 0");
      scene.gt_scale_source = "manifest";
    }
    if (json->contains("max_disparity")) {
      scene.max_disparity = json->at("max_disparity").get<int>();
      if (scene.max_disparity < 1) throw std::invalid_argument("max_disparity must be >= 1");
      scene.max_disparity_source = "manifest";
    }
  } catch (const std::exception& e) {
    return MakeError(ErrorCode::kParseError, "'" + manifest.string() +
                                                 "' needs \"left\", \"right\" and \"ground_truth\" file names "
                                                 "(and optional positive \"gt_scale\", \"max_disparity\"): " +
                                                 e.what());
  }
  return std::optional<StereoScene>(scene);
}

Expected<std::optional<StereoScene>> FromFolder(const fs::path& folder) {
  auto manifest = FromManifest(folder);
  if (!manifest.ok() || manifest->has_value()) return manifest;
  const Candidates c = Scan(folder);
  StereoScene scene;
  scene.name = folder.filename().string();
  int left_number = -1;
  if (c.left_named && c.right_named) {
    scene.left = *c.left_named;
    scene.right = *c.right_named;
  } else if (c.numbered.size() >= 2) {
    left_number = c.numbered.begin()->first;
    scene.left = c.numbered.begin()->second;
    scene.right = c.numbered.rbegin()->second;
  } else {
    return std::optional<StereoScene>();
  }
  if (left_number >= 0 && c.disp_numbered.count(left_number) != 0) {
    scene.ground_truth = PreferFloat(c.disp_numbered.at(left_number));
  } else if (!c.disp_other.empty()) {
    scene.ground_truth = PreferFloat(c.disp_other);
  } else if (c.disp_numbered.size() == 1) {
    scene.ground_truth = PreferFloat(c.disp_numbered.begin()->second);
  } else {
    return std::optional<StereoScene>();
  }
  if (const auto ndisp = CalibNdisp(folder); ndisp && *ndisp > 1) {
    scene.max_disparity = *ndisp - 1;
    scene.max_disparity_source = "calib.txt";
  }
  return std::optional<StereoScene>(scene);
}

// Stored ground-truth value per px of disparity: the power of two nearest (in log scale) to
// the median ratio between the stored values and a census disparity of the pair.
Expected<double> EstimateScale(const cv::Mat& left, const cv::Mat& right, const cv::Mat& stored) {
  double max_value = 0.0;
  cv::minMaxLoc(stored, nullptr, &max_value);
  vision::DisparityOptions options;
  options.method = vision::DisparityMethod::kCensus;
  options.max_disparity = std::clamp(static_cast<int>(std::ceil(max_value)), 1, left.cols / 2);
  auto result = vision::ComputeDisparity(left, right, options);
  if (!result.ok()) return result.error();
  std::vector<double> ratios;
  for (int y = 0; y < stored.rows; ++y) {
    const float* s = stored.ptr<float>(y);
    const float* d = result->disparity.ptr<float>(y);
    for (int x = 0; x < stored.cols; ++x) {
      if (s[x] > 0.0f && std::isfinite(s[x]) && std::isfinite(d[x]) && d[x] >= 2.0f) ratios.push_back(s[x] / d[x]);
    }
  }
  if (ratios.size() < 100) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     "cannot estimate the ground-truth scale (too few matched pixels); give \"gt_scale\" in pair.json");
  }
  const double ratio = Median(ratios);
  const double exponent = std::clamp(std::round(std::log2(std::max(ratio, 1e-3))), 0.0, 8.0);
  return std::pow(2.0, exponent);
}

}  // namespace

Expected<std::vector<StereoScene>> DiscoverStereoScenes(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return MakeError(ErrorCode::kNotFound, "stereo data folder '" + dir.string() + "' does not exist");
  }
  std::vector<StereoScene> scenes;
  auto self = FromFolder(dir);
  if (!self.ok()) return self.error();
  if (self->has_value()) {
    scenes.push_back(**self);
    return scenes;
  }
  std::vector<fs::path> folders;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory(ec)) folders.push_back(entry.path());
  }
  std::sort(folders.begin(), folders.end());
  for (const fs::path& folder : folders) {
    auto scene = FromFolder(folder);
    if (!scene.ok()) return scene.error();
    if (scene->has_value()) scenes.push_back(**scene);
  }
  if (scenes.empty()) {
    return MakeError(ErrorCode::kNotFound,
                     "no stereo pair found in '" + dir.string() +
                         "' or its sub-folders (expected im<N>/view<N> or left/right images with disp<N>[GT] "
                         "ground truth, or a pair.json naming them)");
  }
  return scenes;
}

Expected<LoadedStereoScene> LoadStereoScene(const StereoScene& scene) {
  LoadedStereoScene loaded;
  loaded.scene = scene;
  auto left = ReadImage(scene.left, ImageRead::kColor);
  if (!left.ok()) return left.error();
  auto right = ReadImage(scene.right, ImageRead::kColor);
  if (!right.ok()) return right.error();
  loaded.left = *left;
  loaded.right = *right;
  if (left->size() != right->size()) {
    return MakeError(ErrorCode::kInvalidArgument, "scene '" + scene.name + "': left and right images differ in size");
  }
  cv::Mat stored;
  const bool pfm = Lower(scene.ground_truth.extension().string()) == ".pfm";
  if (pfm) {
    auto gt = ReadPfm(scene.ground_truth);
    if (!gt.ok()) return gt.error();
    if (gt->channels() != 1) {
      return MakeError(ErrorCode::kUnsupported, "ground truth '" + scene.ground_truth.string() + "' has 3 channels");
    }
    stored = *gt;
  } else {
    auto gt = ReadImage(scene.ground_truth, ImageRead::kUnchanged);
    if (!gt.ok()) return gt.error();
    if (gt->channels() != 1) {
      return MakeError(ErrorCode::kUnsupported,
                       "ground truth '" + scene.ground_truth.string() + "' is not a one-channel image");
    }
    gt->convertTo(stored, CV_32F);
  }
  if (stored.size() != left->size()) {
    return MakeError(ErrorCode::kInvalidArgument, "scene '" + scene.name + "': ground truth " +
                                                      std::to_string(stored.cols) + "x" + std::to_string(stored.rows) +
                                                      " does not match the images");
  }
  if (loaded.scene.gt_scale <= 0.0) {
    if (pfm) {
      loaded.scene.gt_scale = 1.0;
      loaded.scene.gt_scale_source = "pfm";
    } else {
      auto scale = EstimateScale(*left, *right, stored);
      if (!scale.ok()) return MakeError(scale.error().code, "scene '" + scene.name + "': " + scale.error().message);
      loaded.scene.gt_scale = *scale;
      loaded.scene.gt_scale_source = "estimated";
    }
  }
  stored.convertTo(loaded.ground_truth, CV_32F, 1.0 / loaded.scene.gt_scale);
  if (loaded.scene.max_disparity < 0) {
    double max_value = 0.0;
    cv::Mat known = (loaded.ground_truth > 0.0f) & (loaded.ground_truth < 1e30f);
    if (cv::countNonZero(known) == 0) {
      return MakeError(ErrorCode::kInvalidArgument, "scene '" + scene.name + "': ground truth has no known pixel");
    }
    cv::minMaxLoc(loaded.ground_truth, nullptr, &max_value, nullptr, nullptr, known);
    loaded.scene.max_disparity = static_cast<int>(std::ceil(max_value)) + 1;
    loaded.scene.max_disparity_source = "ground truth";
  }
  loaded.scene.max_disparity = std::min(loaded.scene.max_disparity, left->cols - 1);
  return loaded;
}

}  // namespace anthesis::cli
