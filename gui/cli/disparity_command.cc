// `anthesis disparity --method census|sgm LEFT RIGHT --max-disp N --out D.pfm [--json]`:
// dense disparity of a rectified pair, written as float32 PFM (invalid = +inf), with timings
// and density on stdout (a line, or JSON; fields in docs/json/disparity.md).
#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "gui/cli/pfm_io.h"
#include "vision/disparity.h"
#include "vision/disparity_visual.h"

namespace anthesis::cli {

namespace {

struct DisparityArgs {
  std::string left;
  std::string right;
  std::string out;
  std::string png;
  std::string method = "sgm";
  std::string census = "9x7";
  std::string subpixel = "equiangular";
  std::vector<std::string> rois;
  int max_disparity = -1;
  int aggregation = 5;
  int paths = 8;
  int p1 = -1;
  int p2 = -1;
  int p2_scale = -1;
  int threads = 2;
  bool no_lr_check = false;
  bool fill = false;
  bool no_median = false;
  bool json = false;
};

Expected<cv::Size> ParseWindow(const std::string& text) {
  int w = 0;
  int h = 0;
  char x = 0;
  std::istringstream in(text);
  if (!(in >> w >> x >> h) || (x != 'x' && x != 'X') || !in.eof()) {
    return MakeError(ErrorCode::kInvalidArgument, "census window '" + text + "' is not WxH (e.g. 9x7)");
  }
  return cv::Size(w, h);
}

Expected<cv::Rect> ParseRoi(const std::string& text) {
  std::istringstream in(text);
  int v[4] = {0, 0, 0, 0};
  bool ok = static_cast<bool>(in >> v[0]);
  for (int i = 1; ok && i < 4; ++i) {
    char comma = 0;
    ok = (in >> comma >> v[i]) && comma == ',';
  }
  if (!ok || !in.eof() || v[2] <= 0 || v[3] <= 0) {
    return MakeError(ErrorCode::kInvalidArgument, "ROI '" + text + "' is not x,y,width,height with positive size");
  }
  return cv::Rect(v[0], v[1], v[2], v[3]);
}

int ValidPixels(const cv::Mat& disparity) {
  int valid = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) valid += std::isfinite(d[x]) ? 1 : 0;
  }
  return valid;
}

Expected<vision::DisparityOptions> OptionsFrom(const DisparityArgs& a) {
  vision::DisparityOptions o;
  auto method = vision::ParseDisparityMethod(a.method);
  if (!method.ok()) return method.error();
  o.method = *method;
  o.max_disparity = a.max_disparity;
  auto window = ParseWindow(a.census);
  if (!window.ok()) return window.error();
  o.census_width = window->width;
  o.census_height = window->height;
  o.aggregation_window = a.aggregation;
  auto fit = vision::ParseSubpixelFit(a.subpixel);
  if (!fit.ok()) return fit.error();
  o.subpixel = *fit;
  o.sgm_paths = a.paths;
  if (a.p1 >= 0) o.sgm_p1 = a.p1;
  if (a.p2 >= 0) o.sgm_p2 = a.p2;
  if (a.p2_scale >= 0) o.sgm_p2_intensity_scale = a.p2_scale;
  o.left_right_check = !a.no_lr_check;
  o.fill_invalid = a.fill;
  o.median_filter = !a.no_median;
  o.threads = a.threads;
  ANTHESIS_RETURN_IF_ERROR(o.Validate());
  return o;
}

void Run(const DisparityArgs& a) {
  const std::string command = "disparity";
  const vision::DisparityOptions options = OrFail(command, OptionsFrom(a));
  std::vector<cv::Rect> rois;
  for (const std::string& text : a.rois) rois.push_back(OrFail(command, ParseRoi(text)));
  const cv::Mat left = OrFail(command, ReadImage(a.left, ImageRead::kGray));
  const cv::Mat right = OrFail(command, ReadImage(a.right, ImageRead::kGray));
  auto matcher = OrFail(command, vision::StereoMatcher::Create(options));
  const vision::DisparityResult result =
      OrFail(command, rois.empty() ? matcher.Compute(left, right) : matcher.ComputeInRois(left, right, rois));
  OrFail(command, WritePfm(a.out, result.disparity));
  if (!a.png.empty()) {
    OrFail(command, WriteImage(a.png, vision::ColorizeDisparity(result.disparity,
                                                               static_cast<float>(options.max_disparity))));
  }
  const int valid = ValidPixels(result.disparity);
  if (a.json) {
    nlohmann::json j = {
        {"method", vision::DisparityMethodName(options.method)},
        {"left", a.left},
        {"right", a.right},
        {"output", a.out},
        {"width", left.cols},
        {"height", left.rows},
        {"max_disparity", options.max_disparity},
        {"census_window", {options.census_width, options.census_height}},
        {"aggregation_window", options.method == vision::DisparityMethod::kCensus ? options.aggregation_window : 0},
        {"sgm_paths", options.method == vision::DisparityMethod::kSgm ? options.sgm_paths : 0},
        {"sgm_p1", options.sgm_p1},
        {"sgm_p2", options.sgm_p2},
        {"sgm_p2_intensity_scale", options.sgm_p2_intensity_scale},
        {"subpixel", vision::SubpixelFitName(options.subpixel)},
        {"left_right_check", options.left_right_check},
        {"fill_invalid", options.fill_invalid},
        {"threads", options.threads},
        {"rois", nlohmann::json::array()},
        {"valid_pixels", valid},
        {"density", result.density},
        {"timings_ms",
         {{"census", result.timings.census_ms},
          {"matching", result.timings.matching_ms},
          {"postprocess", result.timings.postprocess_ms},
          {"total", result.timings.total_ms}}},
    };
    for (const cv::Rect& r : rois) j["rois"].push_back({r.x, r.y, r.width, r.height});
    std::cout << j.dump(2) << '\n';
  } else {
    std::cout << vision::DisparityMethodName(options.method) << ' ' << left.cols << 'x' << left.rows << " disparities 0.."
              << options.max_disparity << ": density " << result.density * 100.0 << " %, "
              << result.timings.total_ms << " ms -> " << a.out << '\n';
  }
}

}  // namespace

void RegisterDisparityCommand(CLI::App& app) {
  auto args = std::make_shared<DisparityArgs>();
  auto* cmd = app.add_subcommand("disparity", "Dense disparity of a rectified pair (census or SGM) to a PFM file");
  cmd->add_option("LEFT", args->left, "Left (reference) image")->required();
  cmd->add_option("RIGHT", args->right, "Right image")->required();
  cmd->add_option("--method", args->method, "census (local, paper C) or sgm (semi-global)")
      ->capture_default_str();
  cmd->add_option("--max-disp", args->max_disparity, "Largest disparity searched, px (search 0..N)")->required();
  cmd->add_option("--out", args->out, "Output disparity map (.pfm, float32, +inf = invalid)")->required();
  cmd->add_option("--png", args->png, "Also write a colour picture of the map");
  cmd->add_option("--census", args->census, "Census window WxH, odd, W*H-1 <= 64")->capture_default_str();
  cmd->add_option("--aggregation", args->aggregation, "census: odd box window of Hamming costs (1 = the paper)")
      ->capture_default_str();
  cmd->add_option("--paths", args->paths, "sgm: 4 or 8 aggregation paths")->capture_default_str();
  cmd->add_option("--p1", args->p1, "sgm: penalty for a 1 px disparity change (default 12)");
  cmd->add_option("--p2", args->p2, "sgm: penalty for larger changes (default 120)");
  cmd->add_option("--p2-scale", args->p2_scale,
                  "sgm: P2 drops to P2 / (1 + g / scale) across a step of g grey levels (0 = constant; default 8)");
  cmd->add_option("--subpixel", args->subpixel, "none, parabola or equiangular")->capture_default_str();
  cmd->add_flag("--no-lr-check", args->no_lr_check, "Keep pixels whose left-right match disagrees");
  cmd->add_flag("--no-median", args->no_median, "Skip the 3x3 median of the final map");
  cmd->add_flag("--fill", args->fill, "Fill invalid pixels from the background side (dense map)");
  cmd->add_option("--roi", args->rois, "Only inside x,y,w,h (repeat for several)");
  cmd->add_option("--threads", args->threads, "Worker threads (0 = all cores)")->capture_default_str();
  cmd->add_flag("--json", args->json, "Print timings and density as JSON");
  cmd->callback([args] { Run(*args); });
}

}  // namespace anthesis::cli
