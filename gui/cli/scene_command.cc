// `anthesis scene render`: renders simulated views with their ground truth (images, instance
// masks, truth JSON, optional part masks and depth maps): flower scenes of either species, stereo
// pairs (gantry move or binocular head), and chessboard calibration views. Files and fields:
// docs/json/scene.md.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "robot/sim/chessboard_scene.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"
#include "robot/sim/stereo_views.h"
#include "robot/sim/truth_json.h"

namespace anthesis::cli {
namespace {

namespace fs = std::filesystem;
using robot::sim::RenderedView;

constexpr const char* kCommand = "scene render";

struct SceneRenderArgs {
  std::string species = "cantaloupe";
  int64_t seed = 1;
  int count = 1;
  std::string out;
  std::string flowers;      // "K" or "MIN-MAX"
  std::string depth_range;  // "MIN,MAX" mm
  std::string light = "varied";
  bool no_noise = false;
  bool no_blur = false;
  int width = 640;
  int height = 480;
  std::string intrinsics;  // "fx,fy,cx,cy"
  std::string distortion;  // comma list
  std::string lens = "pinhole5";
  std::string eye, target, up;  // camera pose, world mm
  std::string stereo = "none";
  std::string gantry_offset = "30,0,0";
  double baseline_mm = robot::sim::kPaperHBaselineMm;
  std::string chessboard;  // "COLSxROWS"
  double square_mm = 25.0;
  std::string depth = "none";  // none, png16, tiff
  bool parts = false;
  int threads = 0;
};

Error BadInput(const std::string& message) { return MakeError(ErrorCode::kInvalidArgument, message); }

Expected<std::vector<double>> ParseNumbers(const std::string& text, const std::string& what,
                                           size_t expected) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      values.push_back(v);
    } catch (const std::exception&) {
      return BadInput(what + ": '" + text + "' is not a comma-separated list of numbers");
    }
  }
  if (expected != 0 && values.size() != expected) {
    return BadInput(what + " needs " + std::to_string(expected) + " comma-separated numbers, got '" +
                    text + "'");
  }
  return values;
}

Expected<Eigen::Vector3d> ParseVector(const std::string& text, const std::string& what) {
  auto v = ParseNumbers(text, what, 3);
  if (!v.ok()) return v.error();
  return Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
}

Expected<calibration::CameraModel> BuildCamera(const SceneRenderArgs& a) {
  if (a.width < 16 || a.height < 16 || a.width > 8192 || a.height > 8192) {
    return BadInput("image size must be between 16 and 8192 px, got " + std::to_string(a.width) +
                    "x" + std::to_string(a.height));
  }
  // Paper C's camera, scaled to the requested size.
  calibration::CameraModel camera = calibration::CameraModel::PaperC();
  const double sx = a.width / 640.0, sy = a.height / 480.0;
  camera.width = a.width;
  camera.height = a.height;
  camera.fx *= sx;
  camera.cx = (camera.cx + 0.5) * sx - 0.5;
  camera.fy *= sy;
  camera.cy = (camera.cy + 0.5) * sy - 0.5;
  if (!a.intrinsics.empty()) {
    auto k = ParseNumbers(a.intrinsics, "--intrinsics", 4);
    if (!k.ok()) return k.error();
    camera.fx = (*k)[0];
    camera.fy = (*k)[1];
    camera.cx = (*k)[2];
    camera.cy = (*k)[3];
  }
  auto lens = calibration::ParseLensModel(a.lens);
  if (!lens.ok()) return lens.error();
  if (*lens != camera.lens && a.distortion.empty()) {
    camera.distortion.assign(static_cast<size_t>(calibration::DistortionCount(*lens)), 0.0);
  }
  camera.lens = *lens;
  if (!a.distortion.empty()) {
    auto d = ParseNumbers(a.distortion, "--distortion", 0);
    if (!d.ok()) return d.error();
    camera.distortion = *d;
  }
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  return camera;
}

Expected<std::optional<Rigid3>> BuildPose(const SceneRenderArgs& a) {
  if (a.eye.empty() && a.target.empty()) return std::optional<Rigid3>();
  if (a.eye.empty() || a.target.empty()) {
    return BadInput("--camera-eye and --camera-target go together");
  }
  auto eye = ParseVector(a.eye, "--camera-eye");
  if (!eye.ok()) return eye.error();
  auto target = ParseVector(a.target, "--camera-target");
  if (!target.ok()) return target.error();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (!a.up.empty()) {
    auto u = ParseVector(a.up, "--camera-up");
    if (!u.ok()) return u.error();
    up = *u;
  }
  const Eigen::Vector3d view = *target - *eye;
  if (view.norm() < 1e-6) return BadInput("--camera-eye and --camera-target must differ");
  if (up.norm() < 1e-9 || up.normalized().cross(view.normalized()).norm() < 1e-6) {
    return BadInput("--camera-up must not be zero or parallel to the viewing direction");
  }
  return std::optional<Rigid3>(LookAt(*eye, *target, up.normalized()));
}

// Writes one view's files; returns the index entry.
nlohmann::json WriteView(const fs::path& dir, const std::string& prefix, const RenderedView& view,
                         const robot::sim::World& world, uint64_t seed, const SceneRenderArgs& a) {
  nlohmann::json files = {{"image", prefix + ".png"}, {"instance_mask", prefix + "_mask.png"}};
  OrFail(kCommand, WriteImage(dir / (prefix + ".png"), view.image));
  OrFail(kCommand, WriteImage(dir / (prefix + "_mask.png"), view.instance_mask));
  if (a.parts) {
    files["part_mask"] = prefix + "_parts.png";
    OrFail(kCommand, WriteImage(dir / (prefix + "_parts.png"), view.part_mask));
  }
  if (a.depth == "png16") {
    cv::Mat depth16;
    view.depth_mm.convertTo(depth16, CV_16U, 10.0);  // 0.1 mm units, saturates at 6553.5 mm
    files["depth"] = prefix + "_depth.png";
    OrFail(kCommand, WriteImage(dir / (prefix + "_depth.png"), depth16));
  } else if (a.depth == "tiff") {
    files["depth"] = prefix + "_depth.tiff";
    OrFail(kCommand, WriteImage(dir / (prefix + "_depth.tiff"), view.depth_mm));
  }
  nlohmann::json truth = robot::sim::ViewTruthToJson(view.truth);
  truth["seed"] = seed;
  truth["species"] = vision::SpeciesName(world.species);
  truth["conditions"] = robot::sim::ConditionsToJson(world);
  truth["files"] = files;
  truth["depth_format"] = a.depth;
  OrFail(kCommand, WriteJsonFile(dir / (prefix + ".json"), truth));
  nlohmann::json entry = files;
  entry["truth"] = prefix + ".json";
  return entry;
}

void RunSceneRender(const SceneRenderArgs& a) {
  auto species = vision::ParseSpecies(a.species);
  if (!species.ok()) Fail(kCommand, species.error());
  if (a.seed < 0) Fail(kCommand, BadInput("--seed must be >= 0"));
  if (a.count < 1 || a.count > 100000) Fail(kCommand, BadInput("--count must be between 1 and 100000"));
  if (a.out.empty()) Fail(kCommand, BadInput("--out DIR is required"));
  if (a.stereo != "none" && a.stereo != "gantry" && a.stereo != "binocular") {
    Fail(kCommand, BadInput("--stereo must be none, gantry or binocular, got '" + a.stereo + "'"));
  }
  if (a.depth != "none" && a.depth != "png16" && a.depth != "tiff") {
    Fail(kCommand, BadInput("--depth must be none, png16 or tiff, got '" + a.depth + "'"));
  }
  if (a.threads < 0) Fail(kCommand, BadInput("--threads must be >= 0"));
  const calibration::CameraModel camera = OrFail(kCommand, BuildCamera(a));
  const std::optional<Rigid3> pose = OrFail(kCommand, BuildPose(a));
  const robot::sim::LightPreset light = OrFail(kCommand, robot::sim::ParseLightPreset(a.light));
  Eigen::Vector3d gantry_offset = Eigen::Vector3d::Zero();
  if (a.stereo == "gantry") gantry_offset = OrFail(kCommand, ParseVector(a.gantry_offset, "--gantry-offset"));
  if (a.stereo == "binocular" && (!std::isfinite(a.baseline_mm) || a.baseline_mm == 0.0)) {
    Fail(kCommand, BadInput("--baseline must be a non-zero number of mm"));
  }

  // Flower scenes or chessboard views.
  std::optional<robot::sim::ChessboardSceneOptions> board_options;
  robot::sim::SceneOptions scene = robot::sim::SceneOptions::ForSpecies(*species);
  if (!a.chessboard.empty()) {
    robot::sim::ChessboardSceneOptions b;
    int cols = 0, rows = 0;
    char x = 0, extra = 0;
    if (std::sscanf(a.chessboard.c_str(), "%d%c%d%c", &cols, &x, &rows, &extra) != 3 || x != 'x') {
      Fail(kCommand, BadInput("--chessboard must look like 9x6 (inner corners), got '" + a.chessboard + "'"));
    }
    b.inner_cols = cols;
    b.inner_rows = rows;
    b.square_mm = a.square_mm;
    b.light = a.light == "varied" ? robot::sim::LightPreset::kLab : light;
    b.sensor_noise = !a.no_noise;
    b.blur = false;
    OrFail(kCommand, b.Validate());
    board_options = b;
  } else {
    scene.camera = camera;
    scene.framing_camera_from_world = pose;
    scene.light = light;
    scene.sensor_noise = !a.no_noise;
    scene.blur = !a.no_blur;
    if (!a.flowers.empty()) {
      int lo = 0, hi = 0;
      char dash = 0, extra = 0;
      const int n = std::sscanf(a.flowers.c_str(), "%d%c%d%c", &lo, &dash, &hi, &extra);
      if (n == 1) {
        hi = lo;
      } else if (n != 3 || dash != '-') {
        Fail(kCommand, BadInput("--flowers must be K or MIN-MAX, got '" + a.flowers + "'"));
      }
      scene.min_flowers = lo;
      scene.max_flowers = hi;
    }
    if (!a.depth_range.empty()) {
      auto d = OrFail(kCommand, ParseNumbers(a.depth_range, "--depth-range", 2));
      scene.depth_min_mm = d[0];
      scene.depth_max_mm = d[1];
    }
    OrFail(kCommand, scene.Validate());
  }

  robot::sim::RenderOptions render_options;
  render_options.threads = a.threads;
  const robot::sim::SceneRenderer renderer =
      OrFail(kCommand, robot::sim::SceneRenderer::Create(camera, render_options));
  const fs::path dir(a.out);
  if (const Status made = EnsureDirectory(dir); !made.ok()) {
    Fail(kCommand, BadInput(made.error().message));  // an unusable --out is a bad argument
  }

  nlohmann::json views = nlohmann::json::array();
  ProgressBar progress("rendering");
  for (int i = 0; i < a.count; ++i) {
    const auto seed = static_cast<uint64_t>(a.seed) + static_cast<uint64_t>(i);
    char name[64];
    robot::sim::World world;
    Rigid3 first;
    if (board_options) {
      world = OrFail(kCommand, robot::sim::MakeChessboardWorld(*board_options, seed));
      first = pose ? *pose
                   : OrFail(kCommand, robot::sim::SampleChessboardCameraPose(
                                          camera, *world.chessboard, {}, seed));
      std::snprintf(name, sizeof(name), "board_%06llu", static_cast<unsigned long long>(seed));
    } else {
      world = OrFail(kCommand, robot::sim::GenerateWorld(scene, seed));
      first = world.framing_camera_from_world;
      std::snprintf(name, sizeof(name), "scene_%06llu", static_cast<unsigned long long>(seed));
    }
    nlohmann::json entry = {{"seed", seed}};
    if (a.stereo == "none") {
      const RenderedView view = OrFail(kCommand, renderer.Render(world, first));
      entry["view"] = WriteView(dir, name, view, world, seed, a);
    } else {
      const robot::sim::ViewPair pair =
          a.stereo == "gantry"
              ? OrFail(kCommand, robot::sim::RenderGantryPair(renderer, world, first, gantry_offset))
              : OrFail(kCommand, robot::sim::RenderBinocularPair(renderer, world, first, a.baseline_mm));
      const std::string suffix_a = a.stereo == "gantry" ? "_first" : "_left";
      const std::string suffix_b = a.stereo == "gantry" ? "_second" : "_right";
      entry[suffix_a.substr(1)] = WriteView(dir, name + suffix_a, pair.first, world, seed, a);
      entry[suffix_b.substr(1)] = WriteView(dir, name + suffix_b, pair.second, world, seed, a);
      entry["second_from_first"] = robot::sim::PoseToJson(pair.second_from_first);
    }
    views.push_back(entry);
    progress.Update(static_cast<double>(i + 1) / a.count, name);
  }
  progress.Finish();
  nlohmann::json index = {{"species", board_options ? "none" : a.species},
                          {"kind", board_options ? "chessboard" : "flowers"},
                          {"first_seed", a.seed},
                          {"count", a.count},
                          {"stereo", a.stereo},
                          {"camera", robot::sim::CameraModelToJson(camera)},
                          {"views", views}};
  if (a.stereo == "gantry") index["gantry_offset_mm"] = {gantry_offset.x(), gantry_offset.y(), gantry_offset.z()};
  if (a.stereo == "binocular") index["baseline_mm"] = a.baseline_mm;
  OrFail(kCommand, WriteJsonFile(dir / "scenes.json", index));
  std::cout << "wrote " << a.count << (a.stereo == "none" ? " view(s)" : " view pair(s)") << " to "
            << dir.string() << '\n';
}

}  // namespace

void RegisterSceneRenderCommand(CLI::App& scene) {
  auto args = std::make_shared<SceneRenderArgs>();
  auto* cmd = scene.add_subcommand(
      "render", "Render simulated views with ground truth (image, instance mask, truth JSON)");
  cmd->add_option("--species", args->species, "cantaloupe or chrysanthemum")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the first view; view i uses seed + i")->capture_default_str();
  cmd->add_option("--count", args->count, "Number of views (or pairs)")->capture_default_str();
  cmd->add_option("--out", args->out, "Output folder (created)")->required();
  cmd->add_option("--flowers", args->flowers, "Flowers per scene: K or MIN-MAX (default: species range)");
  cmd->add_option("--depth-range", args->depth_range,
                  "Pistil depth range in the camera, MIN,MAX mm (default: cantaloupe 200,370; "
                  "chrysanthemum 150,600)");
  cmd->add_option("--light", args->light, "varied, direct, backlight, overcast, dappled or lab")
      ->capture_default_str();
  cmd->add_flag("--no-noise", args->no_noise, "No sensor noise");
  cmd->add_flag("--no-blur", args->no_blur, "No defocus or motion blur");
  cmd->add_option("--width", args->width, "Image width in px (paper C's intrinsics are scaled)")
      ->capture_default_str();
  cmd->add_option("--height", args->height, "Image height in px")->capture_default_str();
  cmd->add_option("--intrinsics", args->intrinsics, "fx,fy,cx,cy in px (default: paper C's)");
  cmd->add_option("--distortion", args->distortion,
                  "Distortion coefficients in OpenCV order (default: paper C's k1,k2,p1,p2,k3)");
  cmd->add_option("--lens", args->lens, "pinhole5, pinhole8 or fisheye")->capture_default_str();
  cmd->add_option("--camera-eye", args->eye, "Camera centre x,y,z in world mm (default: species framing)");
  cmd->add_option("--camera-target", args->target, "Point the camera looks at, x,y,z world mm");
  cmd->add_option("--camera-up", args->up, "Image-up direction x,y,z (default 0,0,1)");
  cmd->add_option("--stereo", args->stereo, "none, gantry (camera moved by --gantry-offset) or binocular")
      ->capture_default_str();
  cmd->add_option("--gantry-offset", args->gantry_offset, "Gantry move dx,dy,dz in world mm")
      ->capture_default_str();
  cmd->add_option("--baseline", args->baseline_mm, "Binocular baseline in mm")->capture_default_str();
  cmd->add_option("--chessboard", args->chessboard,
                  "Render chessboard calibration views instead: inner corners COLSxROWS, e.g. 9x6");
  cmd->add_option("--square", args->square_mm, "Chessboard square size in mm")->capture_default_str();
  cmd->add_option("--depth", args->depth, "Depth map: none, png16 (0.1 mm units) or tiff (float mm)")
      ->capture_default_str();
  cmd->add_flag("--parts", args->parts, "Also write the part-label mask");
  cmd->add_option("--threads", args->threads, "Render threads (0 = all cores)")->capture_default_str();
  cmd->callback([args] { RunSceneRender(*args); });
}

}  // namespace anthesis::cli
