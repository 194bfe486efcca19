// `anthesis locate --rig PROFILE --left L --right R [--motion-mm dx,dy,dz] [--json]`: the 3D
// flowers of one view pair, in the reference (left / first) camera frame, mm. A rig with a
// stereo section is a binocular head (paper H: stamen matching and triangulation); a rig with
// one camera takes two views moved by the gantry (paper C: dense disparity, depth at the
// pistil). Fields: docs/json/locate.md.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "robot/rig_profile.h"
#include "vision/flower_locator.h"

namespace anthesis::cli {

namespace {

constexpr const char* kCommand = "locate";

struct LocateArgs {
  std::string rig = "pollinator";
  std::string left;
  std::string right;
  std::string motion;
  std::string species;
  std::string overlay;
  double min_depth_mm = 0.0;
  double max_depth_mm = 0.0;
  int coarse_window_px = vision::LocatorOptions{}.coarse_window_px;
  int two_view_run_in_px = vision::LocatorOptions{}.two_view_run_in_px;
  bool json = false;
};

Expected<Eigen::Vector3d> ParseMotion(const std::string& text) {
  Eigen::Vector3d m;
  std::istringstream in(text);
  char c1 = 0;
  char c2 = 0;
  if (!(in >> m.x() >> c1 >> m.y() >> c2 >> m.z()) || c1 != ',' || c2 != ',' || !in.eof() || !m.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "--motion-mm '" + text + "' is not dx,dy,dz in mm");
  }
  return m;
}

Expected<calibration::CameraModel> CameraOf(const robot::RigProfile& rig, const std::string& name) {
  const robot::CameraProfile* camera = rig.FindCamera(name);
  if (camera == nullptr) return MakeError(ErrorCode::kNotFound, "rig '" + rig.name + "' has no camera '" + name + "'");
  if (!camera->intrinsics) {
    return MakeError(ErrorCode::kUnsupported, "camera '" + name + "' of rig '" + rig.name + "' names a calibration file ('" +
                                                  camera->calibration_file.string() +
                                                  "'); locate needs inline intrinsics until camera files can be read");
  }
  return *camera->intrinsics;
}

nlohmann::json Vec(const Eigen::Vector3d& v) {
  if (!v.allFinite()) return nullptr;
  return {v.x(), v.y(), v.z()};
}

nlohmann::json Vec2(const Eigen::Vector2d& v) {
  if (!v.allFinite()) return nullptr;
  return {v.x(), v.y()};
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void Run(const LocateArgs& a) {
  const robot::RigProfile rig = OrFail(kCommand, robot::LoadRigProfile(robot::RigProfilePath(a.rig)));
  const bool binocular = rig.stereo.has_value();
  vision::Species species = binocular ? vision::Species::kChrysanthemum : vision::Species::kCantaloupe;
  if (!a.species.empty()) species = OrFail(kCommand, vision::ParseSpecies(a.species));
  const cv::Mat left = OrFail(kCommand, ReadImage(a.left, ImageRead::kColor));
  const cv::Mat right = OrFail(kCommand, ReadImage(a.right, ImageRead::kColor));

  std::optional<vision::RectifiedStereo> stereo;
  Eigen::Vector3d motion = Eigen::Vector3d::Zero();
  calibration::CameraModel reference;
  if (binocular) {
    if (!a.motion.empty()) {
      Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--motion-mm is for one-camera rigs; rig '" + rig.name +
                                                                "' is a binocular head"));
    }
    reference = OrFail(kCommand, CameraOf(rig, rig.stereo->left));
    const calibration::CameraModel right_camera = OrFail(kCommand, CameraOf(rig, rig.stereo->right));
    const Rigid3 right_from_left = OrFail(kCommand, rig.RightFromLeft());
    stereo = OrFail(kCommand, vision::RectifiedStereo::Create(reference, right_camera, right_from_left));
  } else {
    if (rig.cameras.empty()) Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "rig '" + rig.name + "' has no camera"));
    const robot::CameraProfile& camera = rig.cameras.front();
    reference = OrFail(kCommand, CameraOf(rig, camera.name));
    if (!a.motion.empty()) {
      motion = OrFail(kCommand, ParseMotion(a.motion));
    } else if (rig.pollination) {
      // The carriage moves along its +X between the views; in camera coordinates:
      motion = camera.camera_from_mount.rotation * Eigen::Vector3d(rig.pollination->two_view_baseline_mm, 0.0, 0.0);
    } else {
      Fail(kCommand, MakeError(ErrorCode::kInvalidArgument,
                               "give --motion-mm dx,dy,dz (the camera's move between the views, camera frame, mm)"));
    }
    stereo = OrFail(kCommand, vision::RectifiedStereo::FromMotion(reference, motion));
  }
  if (left.cols != reference.width || left.rows != reference.height) {
    Fail(kCommand, MakeError(ErrorCode::kInvalidArgument,
                             "images are " + std::to_string(left.cols) + "x" + std::to_string(left.rows) + ", rig '" +
                                 rig.name + "' cameras are " + std::to_string(reference.width) + "x" +
                                 std::to_string(reference.height)));
  }
  vision::LocatorOptions options;
  options.detector.species = species;
  options.min_depth_mm = a.min_depth_mm > 0.0 ? a.min_depth_mm : (binocular ? 120.0 : 150.0);
  options.max_depth_mm = a.max_depth_mm > 0.0 ? a.max_depth_mm : (binocular ? 700.0 : 450.0);
  options.coarse_window_px = a.coarse_window_px;
  options.two_view_run_in_px = a.two_view_run_in_px;
  auto locator = OrFail(kCommand, vision::FlowerLocator::Create(*stereo, options));
  const vision::LocateResult result =
      OrFail(kCommand, binocular ? locator.LocateBinocular(left, right) : locator.LocateTwoView(left, right));

  if (!a.overlay.empty()) {
    cv::Mat picture = left.clone();
    for (const vision::LocatedFlower& f : result.flowers) {
      const cv::Point p(static_cast<int>(std::lround(f.pistil_px.x())), static_cast<int>(std::lround(f.pistil_px.y())));
      const bool ok = f.status == vision::LocateStatus::kLocated;
      const cv::Scalar colour = ok ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 230);
      cv::rectangle(picture, f.bbox, colour, 1);
      cv::circle(picture, p, 4, colour, cv::FILLED, cv::LINE_AA);
      char label[64];
      if (ok) {
        std::snprintf(label, sizeof(label), "#%d z %.0f mm", f.id, f.pistil_mm.z());
      } else {
        std::snprintf(label, sizeof(label), "#%d %s", f.id, vision::LocateStatusName(f.status));
      }
      cv::putText(picture, label, f.bbox.tl() + cv::Point(0, -4), cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
    }
    OrFail(kCommand, WriteImage(a.overlay, picture));
  }

  if (a.json) {
    nlohmann::json j = {
        {"rig", rig.name},
        {"mode", binocular ? "binocular" : "two-view"},
        {"species", vision::SpeciesName(species)},
        {"left", a.left},
        {"right", a.right},
        {"motion_mm", binocular ? nlohmann::json(nullptr) : Vec(motion)},
        {"rectification",
         {{"baseline_mm", stereo->rig().baseline_mm},
          {"focal_px", stereo->rig().focal_px},
          {"rotation_deg", stereo->rotation_deg()},
          {"mirrored", stereo->mirrored()},
          {"remapped", !stereo->identity()}}},
        {"depth_range_mm", {options.min_depth_mm, options.max_depth_mm}},
        {"right_detections", result.right_detections},
        {"right_only_unlocated", result.right_only_unlocated},
        {"located", result.matched},
        {"flowers", nlohmann::json::array()},
        {"timings_ms",
         {{"detect", result.timings.detect_ms},
          {"rectify", result.timings.rectify_ms},
          {"disparity", result.timings.disparity_ms},
          {"locate", result.timings.locate_ms},
          {"stereo", result.timings.StereoMs()},
          {"total", result.timings.total_ms}}},
    };
    for (const vision::LocatedFlower& f : result.flowers) {
      nlohmann::json covariance = nlohmann::json::array();
      for (int r = 0; r < 3; ++r) covariance.push_back(Vec(f.pistil_covariance_mm2.row(r).transpose()));
      j["flowers"].push_back({
          {"id", f.id},
          {"status", vision::LocateStatusName(f.status)},
          {"reason", f.reason},
          {"bbox", {f.bbox.x, f.bbox.y, f.bbox.width, f.bbox.height}},
          {"pistil_px", {f.pistil_px.x(), f.pistil_px.y()}},
          {"centre_px", {f.centre_px.x(), f.centre_px.y()}},
          {"score", f.score},
          {"pistil_mm", Vec(f.pistil_mm)},
          {"centre_mm", Vec(f.centre_mm)},
          {"growth_axis", Vec(f.growth_axis)},
          {"axis_source", vision::AxisSourceName(f.axis_source)},
          {"axis_sigma_deg", Num(f.axis_sigma_deg)},
          {"tilt_deg", Num(f.tilt_deg)},
          {"depth_sigma_mm", Num(f.depth_sigma_mm)},
          {"pistil_covariance_mm2", f.status == vision::LocateStatus::kLocated ? covariance : nlohmann::json(nullptr)},
          {"disparity_px", Num(f.disparity_px)},
          {"disparity_sigma_px", Num(f.disparity_sigma_px)},
          {"disparity_pixels", f.disparity_pixels},
          {"right_id", f.right_id},
          {"dense_match", f.dense_match},
          {"match_method", vision::MatchMethodName(f.match_method)},
          {"detected_in", vision::DetectedInName(f.detected_in)},
          {"right_px", Vec2(f.right_px)},
          {"match_score", Num(f.match_score)},
          {"epipolar_error_px", Num(f.epipolar_error_px)},
      });
    }
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::printf("%s, %s (%s), baseline %.2f mm: %d of %zu flowers located (%.1f ms, stereo %.1f ms)\n", rig.name.c_str(),
              binocular ? "binocular" : "two views", vision::SpeciesName(species), stereo->rig().baseline_mm,
              result.matched, result.flowers.size(), result.timings.total_ms, result.timings.StereoMs());
  for (const vision::LocatedFlower& f : result.flowers) {
    if (f.status == vision::LocateStatus::kLocated) {
      std::printf("  #%d pistil (%.1f, %.1f, %.1f) mm +- %.1f mm, axis (%.2f, %.2f, %.2f) [%s]\n", f.id, f.pistil_mm.x(),
                  f.pistil_mm.y(), f.pistil_mm.z(), f.depth_sigma_mm, f.growth_axis.x(), f.growth_axis.y(),
                  f.growth_axis.z(), vision::AxisSourceName(f.axis_source));
    } else {
      std::printf("  #%d %s: %s\n", f.id, vision::LocateStatusName(f.status), f.reason.c_str());
    }
  }
}

}  // namespace

void RegisterLocateCommand(CLI::App& app) {
  auto args = std::make_shared<LocateArgs>();
  auto* cmd = app.add_subcommand("locate", "3D flower positions, growth axes and uncertainty from a view pair");
  cmd->add_option("--rig", args->rig, "Rig profile: a built-in name (pollinator, harvester) or a YAML path")
      ->capture_default_str();
  cmd->add_option("--left", args->left, "Reference view (left camera, or the first view)")->required();
  cmd->add_option("--right", args->right, "Other view (right camera, or the view after the move)")->required();
  cmd->add_option("--motion-mm", args->motion,
                  "One-camera rigs: the camera's move dx,dy,dz between the views, camera frame, mm (default: the "
                  "profile's two-view baseline along the carriage travel)");
  cmd->add_option("--species", args->species, "cantaloupe or chrysanthemum (default: by the rig)");
  cmd->add_option("--min-depth", args->min_depth_mm, "Nearest flower depth to search, mm");
  cmd->add_option("--max-depth", args->max_depth_mm, "Farthest flower depth to search, mm");
  cmd->add_option("--coarse-window", args->coarse_window_px,
                  "Search +- this many px around each flower's half-size disparity (0: the whole working range)")
      ->capture_default_str();
  cmd->add_option("--two-view-run-in", args->two_view_run_in_px,
                  "Two-view: SGM run-in (px) around each flower ROI of the full-size passes")
      ->capture_default_str();
  cmd->add_option("--overlay", args->overlay, "Write the left image with the located flowers drawn on it");
  cmd->add_flag("--json", args->json, "Print the result as JSON");
  cmd->callback([args] { Run(*args); });
}

}  // namespace anthesis::cli
