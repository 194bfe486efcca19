// `anthesis detect --species S IMAGE [--camera CAM.yaml] [--overlay-out O.png] [--json]`: flowers with pistil A,
// ellipse centre B, growth orientation, tilt, score (and stamen centroids), plus timings.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "calibration/camera_file.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/vision_json.h"
#include "vision/detector.h"
#include "vision/overlay.h"

namespace anthesis::cli {

namespace {

struct DetectArgs {
  std::string species;
  std::string method = "best";
  std::string stamens;  // "", fcm or yellowness ("": yellowness, fcm with the fcm methods)
  std::string image;
  std::string overlay_out;
  bool json = false;
  bool no_contours = false;
  std::string camera;  // calibration file of the image's camera (optional)
};

void PrintTable(const vision::DetectionResult& result) {
  std::printf("%3s %-22s %9s %16s %16s %8s %6s %5s\n", "id", "bbox", "area_px", "pistil A", "centre B",
              "orient", "tilt", "score");
  for (const auto& f : result.flowers) {
    char bbox[40];
    std::snprintf(bbox, sizeof(bbox), "%d,%d %dx%d", f.bbox.x, f.bbox.y, f.bbox.width, f.bbox.height);
    char orient[16];
    if (std::isfinite(f.orientation_deg)) {
      std::snprintf(orient, sizeof(orient), "%.1f", f.orientation_deg);
    } else {
      std::snprintf(orient, sizeof(orient), "-");
    }
    std::printf("%3d %-22s %9d %7.1f,%-8.1f %7.1f,%-8.1f %8s %6.1f %5.2f\n", f.id, bbox, f.area_px, f.pistil.x,
                f.pistil.y, f.ellipse.centre.x, f.ellipse.centre.y, orient, f.tilt_deg, f.score);
  }
  std::printf("%zu flower(s), %.2f ms\n", result.flowers.size(), result.total_ms);
}

void RunDetect(const DetectArgs& args) {
  const std::string cmd = "detect";
  vision::DetectorOptions options;
  options.species = OrFail(cmd, vision::ParseSpecies(args.species));
  options.segmentation.method = OrFail(cmd, vision::ParseSegmentationMethod(args.method));
  // Paper H's whole method: the FCM segmentation with its FCM stamen step.
  const bool paper_h = options.segmentation.method == vision::SegmentationMethod::kFcm ||
                       options.segmentation.method == vision::SegmentationMethod::kFcmPixel;
  if (args.stamens == "fcm" || (args.stamens.empty() && paper_h)) options.stamen.source = vision::StamenSource::kFcm;
  if (args.stamens == "yellowness") options.stamen.source = vision::StamenSource::kYellowness;
  if (!args.camera.empty()) {
    const auto file = OrFail(cmd, calibration::LoadCalibrationFile(args.camera));
    if (!file.camera) Fail(cmd, MakeError(ErrorCode::kInvalidArgument, "'" + args.camera + "' holds no camera"));
    options.camera = *file.camera;
  }
  const cv::Mat image = OrFail(cmd, ReadImage(args.image));
  if (options.camera && options.camera->width == 0 && options.camera->height == 0) {
    options.camera->width = image.cols;  // a file without the image size (stereo intrinsics.yml)
    options.camera->height = image.rows;
  }
  const vision::DetectionResult result = OrFail(cmd, vision::DetectFlowers(image, options));
  if (!args.overlay_out.empty()) {
    const cv::Mat overlay = OrFail(cmd, vision::RenderOverlay(image, result));
    OrFail(cmd, WriteImage(args.overlay_out, overlay));
  }
  if (!args.json) {
    PrintTable(result);
    if (!args.overlay_out.empty()) std::cout << "overlay written to " << args.overlay_out << '\n';
    return;
  }
  nlohmann::json flowers = nlohmann::json::array();
  for (const auto& f : result.flowers) flowers.push_back(FlowerJson(f, !args.no_contours));
  const nlohmann::json j = {
      {"image", args.image},
      {"width", image.cols},
      {"height", image.rows},
      {"species", vision::SpeciesName(options.species)},
      {"method", vision::SegmentationMethodName(result.method)},
      {"flowers", std::move(flowers)},
      {"overlay", args.overlay_out.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.overlay_out)},
      {"timings_ms", TimingsJson(result.timings, result.total_ms)},
  };
  std::cout << j.dump(2) << '\n';
}

}  // namespace

void RegisterDetectCommand(CLI::App& app) {
  auto args = std::make_shared<DetectArgs>();
  auto* cmd = app.add_subcommand("detect", "Detect flowers: pistil, ellipse, orientation, tilt, stamens");
  cmd->add_option("--species", args->species, "cantaloupe or chrysanthemum")
      ->check(CLI::IsMember({"cantaloupe", "chrysanthemum"}))
      ->required();
  cmd->add_option("--method", args->method, "Segmentation method: best, twolevel, otsu, fcm, fcm-pixel")
      ->check(CLI::IsMember({"best", "twolevel", "otsu", "fcm", "fcm-pixel"}))
      ->capture_default_str();
  cmd->add_option("--stamens", args->stamens,
                  "Chrysanthemum stamens: yellowness (default) or fcm (paper H's S-channel FCM; the default "
                  "with --method fcm or fcm-pixel)")
      ->check(CLI::IsMember({"fcm", "yellowness"}));
  cmd->add_option("image", args->image, "Input image")->required();
  cmd->add_option("--overlay-out", args->overlay_out, "Write the detections drawn on the image (PNG)");
  cmd->add_flag("--json", args->json, "Print the result as JSON (docs/json/detect.md)");
  cmd->add_option("--camera", args->camera,
                  "Calibration file of the camera (OpenCV YAML or ROS camera_info): the growth axis is then "
                  "measured free of lens distortion and perspective, and its 3D direction is reported");
  cmd->add_flag("--no-contours", args->no_contours, "Leave the contour point lists out of the JSON");
  cmd->callback([args] { RunDetect(*args); });
}

}  // namespace anthesis::cli
