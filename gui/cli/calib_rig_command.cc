// `anthesis calib gantry --board 9x6 --square-mm S --camera CAM.yaml VIEWS.yaml [--board-origin-mm X,Y,Z]
//  [--json OUT]`: camera to gantry from images of a fixed board taken at commanded carriage positions.
// `anthesis calib handeye --board 9x6 --square-mm S --camera CAM.yaml VIEWS.yaml [--eye-to-hand]
//  [--json OUT]`: hand-eye from images taken at known arm poses.
// VIEWS.yaml lists the images (paths relative to the file) with the position or pose of each
// (docs/json/calib-rig.md).
#include <cstdio>
#include <iostream>

#include <yaml-cpp/yaml.h>

#include "calibration/camera_file.h"
#include "calibration/chessboard.h"
#include "calibration/rig_calibration.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"

namespace anthesis::cli {

namespace fs = std::filesystem;
namespace cal = anthesis::calibration;
using nlohmann::json;

namespace {

struct RigArgs {
  std::string board;
  double square_mm = 0.0;
  std::string camera;
  std::string views;
  std::string json_path;
  std::string board_origin;  // gantry only
  bool eye_to_hand = false;  // hand-eye only
};

// One entry of VIEWS.yaml: the image and its YAML node (position or pose read by the caller).
struct ViewEntry {
  fs::path image;
  YAML::Node node;
};

Error ViewsError(const std::string& path, const std::string& message) {
  return MakeError(ErrorCode::kParseError, "'" + path + "': " + message);
}

Expected<std::vector<ViewEntry>> ReadViewList(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return MakeError(ErrorCode::kNotFound, "views file '" + path + "' does not exist");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return ViewsError(path, "is not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " + e.msg + ")");
  }
  if (!root.IsMap() || !root["views"] || !root["views"].IsSequence()) return ViewsError(path, "needs a 'views:' list");
  std::vector<ViewEntry> out;
  for (size_t i = 0; i < root["views"].size(); ++i) {
    const YAML::Node v = root["views"][i];
    if (!v.IsMap() || !v["image"] || !v["image"].IsScalar()) {
      return ViewsError(path, "view " + std::to_string(i + 1) + " has no 'image:'");
    }
    fs::path image = v["image"].as<std::string>();
    if (image.is_relative()) image = fs::path(path).parent_path() / image;
    out.push_back({image, v});
  }
  return out;
}

// A list of exactly n finite numbers under `key` of view i.
Expected<std::vector<double>> Numbers(const std::string& path, size_t i, const YAML::Node& node, const char* key, size_t n) {
  const std::string where = "view " + std::to_string(i + 1) + " " + key;
  if (!node[key]) return ViewsError(path, "view " + std::to_string(i + 1) + " has no '" + key + ":'");
  const YAML::Node list = node[key];
  if (!list.IsSequence() || list.size() != n) return ViewsError(path, where + " must be a list of " + std::to_string(n) + " numbers");
  std::vector<double> out;
  for (size_t k = 0; k < n; ++k) {
    double value = 0.0;
    try {
      value = list[k].as<double>();
    } catch (const YAML::Exception&) {
      return ViewsError(path, where + " has a non-numeric entry");
    }
    if (!std::isfinite(value)) return ViewsError(path, where + " has a NaN or infinite entry");
    out.push_back(value);
  }
  return out;
}

// The arm pose of view i: translation_mm and one of rotation_vector_deg (axis * angle) or
// quaternion_wxyz.
Expected<Rigid3> ReadPose(const std::string& path, size_t i, const YAML::Node& view) {
  const YAML::Node pose = view["base_from_gripper"];
  if (!pose || !pose.IsMap()) return ViewsError(path, "view " + std::to_string(i + 1) + " has no 'base_from_gripper:' map");
  auto t = Numbers(path, i, pose, "translation_mm", 3);
  if (!t.ok()) return t.error();
  const Eigen::Vector3d translation((*t)[0], (*t)[1], (*t)[2]);
  if (pose["rotation_vector_deg"]) {
    auto r = Numbers(path, i, pose, "rotation_vector_deg", 3);
    if (!r.ok()) return r.error();
    const Eigen::Vector3d v((*r)[0], (*r)[1], (*r)[2]);
    const double angle = v.norm() * M_PI / 180.0;
    const Eigen::Matrix3d rotation =
        angle > 0 ? Eigen::AngleAxisd(angle, v.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
    return Rigid3(rotation, translation);
  }
  auto q = Numbers(path, i, pose, "quaternion_wxyz", 4);
  if (!q.ok()) {
    return ViewsError(path, "view " + std::to_string(i + 1) + " base_from_gripper needs rotation_vector_deg or quaternion_wxyz");
  }
  const Eigen::Quaterniond quaternion((*q)[0], (*q)[1], (*q)[2], (*q)[3]);
  if (std::abs(quaternion.norm() - 1.0) > 1e-3) {
    return ViewsError(path, "view " + std::to_string(i + 1) + " quaternion_wxyz is not a unit quaternion");
  }
  return Rigid3(quaternion, translation);
}

// The camera the views were taken with: a single camera with a known image size.
cal::CameraModel LoadCamera(const std::string& command, const std::string& path) {
  const cal::CalibrationFile file = OrFail(command, cal::LoadCalibrationFile(path));
  if (!file.camera) Fail(command, MakeError(ErrorCode::kInvalidArgument, "'" + path + "' holds no camera intrinsics"));
  if (!file.image_size_known) {
    Fail(command, MakeError(ErrorCode::kInvalidArgument, "'" + path + "' does not record the image size; convert it with --image-size"));
  }
  return *file.camera;
}

// Detects the board in each image; a view without a complete board is reported and skipped.
struct DetectedViews {
  std::vector<size_t> entry;  // index into the views file of each detected view
  std::vector<cal::BoardObservation> views;
  json rejected = json::array();
};

DetectedViews DetectAll(const std::string& command, const std::vector<ViewEntry>& entries, const cal::ChessboardSpec& board,
                        const cal::CameraModel& camera) {
  DetectedViews out;
  ProgressBar bar(command);
  for (size_t i = 0; i < entries.size(); ++i) {
    bar.Update(static_cast<double>(i) / entries.size(), "detecting " + entries[i].image.filename().string());
    const cv::Mat image = OrFail(command, ReadImage(entries[i].image, ImageRead::kGray));
    if (image.cols != camera.width || image.rows != camera.height) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, "image '" + entries[i].image.string() + "' is " + std::to_string(image.cols) +
                                                               "x" + std::to_string(image.rows) + " but the camera is " +
                                                               std::to_string(camera.width) + "x" + std::to_string(camera.height)));
    }
    const cal::ChessboardDetection d = OrFail(command, cal::DetectChessboard(image, board));
    if (!d.found) {
      out.rejected.push_back({{"name", entries[i].image.string()}, {"reason", "no complete board found"}});
      continue;
    }
    out.entry.push_back(i);
    out.views.push_back(cal::BoardObservation::FromCorners(entries[i].image.string(), image.size(), d.corners, board));
  }
  bar.Finish();
  return out;
}

json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json Vector3Json(const Eigen::Vector3d& v) { return {Finite(v(0)), Finite(v(1)), Finite(v(2))}; }

Eigen::Vector3d RotationVectorDeg(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q);
  return aa.axis() * aa.angle() * 180.0 / M_PI;
}

json PoseJson(const Rigid3& pose) {
  return {{"translation_mm", Vector3Json(pose.translation)},
          {"rotation_vector_deg", Vector3Json(RotationVectorDeg(pose.rotation))},
          {"quaternion_wxyz", {pose.rotation.w(), pose.rotation.x(), pose.rotation.y(), pose.rotation.z()}}};
}

void WriteReport(const std::string& command, const std::string& path, const json& j) {
  if (!path.empty()) {
    OrFail(command, WriteJsonFile(path, j));
    std::printf("wrote %s\n", path.c_str());
  }
}

void RunGantry(const RigArgs& args) {
  const std::string command = "calib gantry";
  const cal::ChessboardSpec board = OrFail(command, cal::ParseChessboardSpec(args.board, args.square_mm));
  cal::GantryCalibrationOptions options;
  if (!args.board_origin.empty()) {
    double x = 0, y = 0, z = 0;
    char extra = 0;
    if (std::sscanf(args.board_origin.c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &extra) != 3 || !std::isfinite(x + y + z)) {
      Fail(command, MakeError(ErrorCode::kInvalidArgument, "board origin '" + args.board_origin + "' is not X,Y,Z in mm"));
    }
    options.board_origin_in_gantry_mm = Eigen::Vector3d(x, y, z);
  }
  const cal::CameraModel camera = LoadCamera(command, args.camera);
  const std::vector<ViewEntry> entries = OrFail(command, ReadViewList(args.views));
  std::vector<Eigen::Vector3d> positions;
  for (size_t i = 0; i < entries.size(); ++i) {
    const std::vector<double> p = OrFail(command, Numbers(args.views, i, entries[i].node, "position_mm", 3));
    positions.emplace_back(p[0], p[1], p[2]);
  }
  const DetectedViews detected = DetectAll(command, entries, board, camera);
  std::vector<cal::GantryObservation> views;
  for (size_t k = 0; k < detected.views.size(); ++k) views.push_back({positions[detected.entry[k]], detected.views[k]});
  const cal::GantryCalibration g = OrFail(command, cal::CalibrateCameraToGantry(camera, views, options));

  json per_view = json::array();
  for (size_t k = 0; k < views.size(); ++k) {
    per_view.push_back({{"name", views[k].view.name}, {"position_mm", Vector3Json(views[k].gantry_position_mm)}, {"rms_px", Finite(g.view_rms_px[k])}});
  }
  json j = {{"command", "calib gantry"},
            {"views", views.size()},
            {"camera_from_gantry", {{"rotation_vector_deg", Vector3Json(RotationVectorDeg(g.camera_from_gantry))},
                                    {"rotation_std_deg", Vector3Json(g.rotation_std_deg)},
                                    {"quaternion_wxyz", {g.camera_from_gantry.w(), g.camera_from_gantry.x(),
                                                         g.camera_from_gantry.y(), g.camera_from_gantry.z()}}}},
            {"axis_moved", g.axis_moved},
            {"axis_scale", Vector3Json(g.axis_scale)},
            {"axis_scale_std", Vector3Json(g.axis_scale_std)},
            {"steps_per_mm_factor", Vector3Json(g.steps_per_mm_factor)},
            {"axis_angles_deg", {{"xy", Finite(g.axis_angles_deg(0))}, {"xz", Finite(g.axis_angles_deg(1))}, {"yz", Finite(g.axis_angles_deg(2))}}},
            {"camera_from_board_at_zero", PoseJson(g.camera_from_board_at_zero)},
            {"translation_observable", g.translation_observable},
            {"camera_in_gantry_at_zero_mm", g.camera_in_gantry_at_zero_mm ? Vector3Json(*g.camera_in_gantry_at_zero_mm) : json(nullptr)},
            {"observability", g.observability},
            {"rms_px", g.rms_px},
            {"linear_fit_rms_mm", g.linear_fit_rms_mm},
            {"per_view", per_view},
            {"rejected_views", detected.rejected}};

  const Eigen::Vector3d r = RotationVectorDeg(g.camera_from_gantry);
  std::printf("camera to gantry: %zu views, RMS %.3f px, straight-line motion fit %.3f mm\n", views.size(), g.rms_px, g.linear_fit_rms_mm);
  std::printf("  camera_from_gantry rotation vector (deg): %.4f %.4f %.4f  +- %.4f %.4f %.4f\n", r.x(), r.y(), r.z(),
              g.rotation_std_deg.x(), g.rotation_std_deg.y(), g.rotation_std_deg.z());
  const char* axes = "XYZ";
  for (int a = 0; a < 3; ++a) {
    if (!g.axis_moved[static_cast<size_t>(a)]) {
      std::printf("  %c: did not move\n", axes[a]);
      continue;
    }
    std::printf("  %c: travel per commanded mm %.5f +- %.5f -> multiply steps/mm by %.5f\n", axes[a], g.axis_scale(a),
                g.axis_scale_std(a), g.steps_per_mm_factor(a));
  }
  if (std::isfinite(g.axis_angles_deg(0))) std::printf("  angle between X and Y: %.3f deg\n", g.axis_angles_deg(0));
  if (g.camera_in_gantry_at_zero_mm) {
    const Eigen::Vector3d& c = *g.camera_in_gantry_at_zero_mm;
    std::printf("  camera centre at gantry zero: %.2f %.2f %.2f mm\n", c.x(), c.y(), c.z());
  }
  std::printf("  %s\n", g.observability.c_str());
  for (const json& rj : detected.rejected) std::printf("  left out %s: %s\n", rj["name"].get<std::string>().c_str(), rj["reason"].get<std::string>().c_str());
  WriteReport(command, args.json_path, j);
}

void RunHandEye(const RigArgs& args) {
  const std::string command = "calib handeye";
  const cal::ChessboardSpec board = OrFail(command, cal::ParseChessboardSpec(args.board, args.square_mm));
  cal::HandEyeOptions options;
  options.setup = args.eye_to_hand ? cal::HandEyeSetup::kEyeToHand : cal::HandEyeSetup::kEyeInHand;
  const cal::CameraModel camera = LoadCamera(command, args.camera);
  const std::vector<ViewEntry> entries = OrFail(command, ReadViewList(args.views));
  std::vector<Rigid3> poses;
  for (size_t i = 0; i < entries.size(); ++i) poses.push_back(OrFail(command, ReadPose(args.views, i, entries[i].node)));
  const DetectedViews detected = DetectAll(command, entries, board, camera);
  std::vector<cal::HandEyeObservation> views;
  for (size_t k = 0; k < detected.views.size(); ++k) views.push_back({poses[detected.entry[k]], detected.views[k]});
  const cal::HandEyeCalibration h = OrFail(command, cal::CalibrateHandEye(camera, views, options));

  const bool in_hand = h.setup == cal::HandEyeSetup::kEyeInHand;
  json parameters = json::object();
  for (const cal::ParameterEstimate& p : h.camera_mount_parameters) {
    parameters[p.name] = {{"value", p.value}, {"std_dev", Finite(p.std_dev)}};
  }
  json per_view = json::array();
  for (size_t k = 0; k < views.size(); ++k) per_view.push_back({{"name", views[k].view.name}, {"rms_px", h.view_rms_px[k]}});
  json j = {{"command", "calib handeye"},
            {"setup", cal::HandEyeSetupName(h.setup)},
            {"views", views.size()},
            {in_hand ? "gripper_from_camera" : "base_from_camera", PoseJson(h.camera_mount)},
            {"camera_mount_parameters", parameters},
            {in_hand ? "base_from_board" : "gripper_from_board", PoseJson(h.board_mount)},
            {"rms_px", h.rms_px},
            {"opencv_rms_px", h.opencv_rms_px},
            {"opencv_method", h.opencv_method},
            {"per_view", per_view},
            {"rejected_views", detected.rejected}};

  std::printf("hand-eye (%s): %zu views, RMS %.3f px after refinement (cv::calibrateHandEye %s: %.3f px)\n",
              cal::HandEyeSetupName(h.setup), views.size(), h.rms_px, h.opencv_method.c_str(), h.opencv_rms_px);
  std::printf("  %s:\n", in_hand ? "gripper_from_camera" : "base_from_camera");
  for (const cal::ParameterEstimate& p : h.camera_mount_parameters) std::printf("    %-3s %12.4f +- %.4f\n", p.name.c_str(), p.value, p.std_dev);
  const Eigen::Vector3d b = h.board_mount.translation;
  std::printf("  %s translation: %.2f %.2f %.2f mm\n", in_hand ? "base_from_board" : "gripper_from_board", b.x(), b.y(), b.z());
  for (const json& rj : detected.rejected) std::printf("  left out %s: %s\n", rj["name"].get<std::string>().c_str(), rj["reason"].get<std::string>().c_str());
  WriteReport(command, args.json_path, j);
}

void AddCommonOptions(CLI::App* cmd, RigArgs* args) {
  cmd->add_option("--board", args->board, "Inner corners COLSxROWS, e.g. 9x6")->required();
  cmd->add_option("--square-mm", args->square_mm, "Edge of one square in mm")->required();
  cmd->add_option("--camera", args->camera, "The camera's calibration file (OpenCV or ROS)")->required();
  cmd->add_option("views", args->views, "YAML list of the images and where each was taken (docs/json/calib-rig.md)")->required();
  cmd->add_option("--json", args->json_path, "Write the result as JSON");
}

}  // namespace

void RegisterCalibGantryCommand(CLI::App& calib) {
  auto* cmd = calib.add_subcommand("gantry", "Camera on the gantry carriage: rotation to the gantry axes and a steps/mm check");
  auto args = std::make_shared<RigArgs>();
  AddCommonOptions(cmd, args.get());
  cmd->add_option("--board-origin-mm", args->board_origin, "Board origin in gantry coordinates X,Y,Z (places the camera)");
  cmd->callback([args] { RunGantry(*args); });
}

void RegisterCalibHandEyeCommand(CLI::App& calib) {
  auto* cmd = calib.add_subcommand("handeye", "Camera on (or watching) an arm: hand-eye from known arm poses");
  auto args = std::make_shared<RigArgs>();
  AddCommonOptions(cmd, args.get());
  cmd->add_flag("--eye-to-hand", args->eye_to_hand, "The camera is fixed and the board rides on the gripper");
  cmd->callback([args] { RunHandEye(*args); });
}

}  // namespace anthesis::cli
