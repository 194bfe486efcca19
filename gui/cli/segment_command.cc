// `anthesis segment [--species S] [--method M] IMAGE --mask-out MASK.png [--json]`: the flower
// mask of one image (8-bit PNG, flower = 255, the rest 0, same size as the image).
#include <iostream>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/vision_json.h"
#include "vision/segmentation.h"

namespace anthesis::cli {

namespace {

struct SegmentArgs {
  std::string species = "cantaloupe";
  std::string method = "best";
  std::string grey;
  std::string image;
  std::string mask_out;
  bool json = false;
};

void RunSegment(const SegmentArgs& args) {
  const std::string cmd = "segment";
  const vision::Species species = OrFail(cmd, vision::ParseSpecies(args.species));
  vision::SegmentationOptions options;
  options.method = OrFail(cmd, vision::ParseSegmentationMethod(args.method));
  if (!args.grey.empty()) options.grey = OrFail(cmd, vision::ParseGreyTransform(args.grey));
  const cv::Mat image = OrFail(cmd, ReadImage(args.image));
  const vision::SegmentationResult result = OrFail(cmd, vision::SegmentFlowers(image, species, options));
  OrFail(cmd, WriteImage(args.mask_out, result.mask));
  nlohmann::json j = SegmentationJson(result);
  j["image"] = args.image;
  j["width"] = image.cols;
  j["height"] = image.rows;
  j["species"] = vision::SpeciesName(species);
  j["mask"] = args.mask_out;
  if (args.json) {
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::cout << "segment " << args.image << " (" << image.cols << "x" << image.rows << ", "
            << vision::SpeciesName(species) << ", " << vision::SegmentationMethodName(result.method)
            << " on " << vision::GreyTransformName(result.grey) << ")\n"
            << "  flower pixels " << j["flower_pixels"].get<int64_t>() << " ("
            << static_cast<int>(100.0 * j["flower_fraction"].get<double>() + 0.5) << " %)";
  if (std::isfinite(result.threshold)) std::cout << ", threshold " << result.threshold;
  std::cout << ", " << vision::TotalMs(result.timings) << " ms\n  mask written to " << args.mask_out << '\n';
}

}  // namespace

void RegisterSegmentCommand(CLI::App& app) {
  auto args = std::make_shared<SegmentArgs>();
  auto* cmd = app.add_subcommand("segment", "Segment the flowers of one image into a binary mask");
  cmd->add_option("--species", args->species, "cantaloupe (yellow petals) or chrysanthemum (white petals)")
      ->check(CLI::IsMember({"cantaloupe", "chrysanthemum"}))
      ->capture_default_str();
  cmd->add_option("--method", args->method,
                  "best (colour-aware), twolevel (paper C), otsu (baseline), fcm (paper H fast FCM), "
                  "fcm-pixel (pixel-wise FCM)")
      ->check(CLI::IsMember({"best", "twolevel", "otsu", "fcm", "fcm-pixel"}))
      ->capture_default_str();
  cmd->add_option("--grey", args->grey,
                  "twolevel/otsu: grey image to threshold (luma, red, yellowness, lab-b, whiteness, "
                  "saturation); default per species");
  cmd->add_option("image", args->image, "Input image (any format OpenCV reads)")->required();
  cmd->add_option("--mask-out", args->mask_out, "Output mask PNG: 8-bit, flower 255, rest 0")->required();
  cmd->add_flag("--json", args->json, "Print the result as JSON (docs/json/segment.md)");
  cmd->callback([args] { RunSegment(*args); });
}

}  // namespace anthesis::cli
