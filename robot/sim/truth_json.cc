#include "robot/sim/truth_json.h"

#include <string>

namespace anthesis::robot::sim {
namespace {

using nlohmann::json;

json Vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }
json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector2d Vec2(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }
Eigen::Vector3d Vec3(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

json RgbJson(const Rgb& c) { return json::array({c.r, c.g, c.b}); }

}  // namespace

json CameraModelToJson(const calibration::CameraModel& camera) {
  return {{"width", camera.width},
          {"height", camera.height},
          {"fx", camera.fx},
          {"fy", camera.fy},
          {"cx", camera.cx},
          {"cy", camera.cy},
          {"lens", calibration::LensModelName(camera.lens)},
          {"distortion", camera.distortion}};
}

Expected<calibration::CameraModel> CameraModelFromJson(const json& j) {
  try {
    calibration::CameraModel camera;
    camera.width = j.at("width").get<int>();
    camera.height = j.at("height").get<int>();
    camera.fx = j.at("fx").get<double>();
    camera.fy = j.at("fy").get<double>();
    camera.cx = j.at("cx").get<double>();
    camera.cy = j.at("cy").get<double>();
    auto lens = calibration::ParseLensModel(j.at("lens").get<std::string>());
    if (!lens.ok()) return lens.error();
    camera.lens = *lens;
    camera.distortion = j.at("distortion").get<std::vector<double>>();
    ANTHESIS_RETURN_IF_ERROR(camera.Validate());
    return camera;
  } catch (const json::exception& e) {
    return MakeError(ErrorCode::kParseError, std::string("camera JSON: ") + e.what());
  }
}

json PoseToJson(const Rigid3& pose) {
  const Eigen::Matrix4d m = pose.Matrix();
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return {{"rotation_wxyz",
           {pose.rotation.w(), pose.rotation.x(), pose.rotation.y(), pose.rotation.z()}},
          {"translation_mm", Vec(pose.translation)},
          {"matrix", rows}};
}

Expected<Rigid3> PoseFromJson(const json& j) {
  try {
    const json& q = j.at("rotation_wxyz");
    const Eigen::Quaterniond rotation(q.at(0).get<double>(), q.at(1).get<double>(),
                                      q.at(2).get<double>(), q.at(3).get<double>());
    const Eigen::Vector3d t = Vec3(j.at("translation_mm"));
    if (!rotation.coeffs().allFinite() || rotation.norm() < 1e-9 || !t.allFinite()) {
      return MakeError(ErrorCode::kInvalidArgument, "pose JSON: rotation and translation must be finite");
    }
    return Rigid3(rotation, t);
  } catch (const json::exception& e) {
    return MakeError(ErrorCode::kParseError, std::string("pose JSON: ") + e.what());
  }
}

json FlowerTruthToJson(const FlowerViewTruth& f) {
  json j = {{"id", f.id},
            {"species", vision::SpeciesName(f.species)},
            {"pistil_px", Vec(f.pistil_px)},
            {"centre_px", Vec(f.centre_px)},
            {"orientation_deg", f.orientation_deg},
            {"arrow_length_px", f.arrow_length_px},
            {"tilt_deg", f.tilt_deg},
            {"visible_pixels", f.visible_pixels},
            {"unoccluded_pixels", f.unoccluded_pixels},
            {"visible_fraction", f.visible_fraction},
            {"pistil_in_image", f.pistil_in_image},
            {"pistil_visible", f.pistil_visible},
            {"bbox", {f.bbox.x, f.bbox.y, f.bbox.width, f.bbox.height}},
            {"pistil_in_world_mm", Vec(f.pistil_in_world)},
            {"ring_centre_in_world_mm", Vec(f.ring_centre_in_world)},
            {"axis_in_world", Vec(f.axis_in_world)},
            {"pistil_in_camera_mm", Vec(f.pistil_in_camera)},
            {"ring_centre_in_camera_mm", Vec(f.ring_centre_in_camera)},
            {"axis_in_camera", Vec(f.axis_in_camera)},
            {"petal_radius_mm", f.petal_radius_mm},
            {"ring_offset_mm", f.ring_offset_mm}};
  if (f.species == vision::Species::kChrysanthemum) {
    j["stamen_visible_pixels"] = f.stamen_visible_pixels;
    j["stamen_centroid_px"] = f.stamen_visible_pixels > 0 ? Vec(f.stamen_centroid_px) : json();
  }
  return j;
}

json ViewTruthToJson(const ViewTruth& truth) {
  json flowers = json::array();
  for (const FlowerViewTruth& f : truth.flowers) flowers.push_back(FlowerTruthToJson(f));
  json j = {{"camera", CameraModelToJson(truth.camera)},
            {"camera_from_world", PoseToJson(truth.camera_from_world)},
            {"light", LightPresetName(truth.light)},
            {"flowers", flowers}};
  if (truth.chessboard) {
    const ChessboardViewTruth& cb = *truth.chessboard;
    json corners = json::array();
    for (const Eigen::Vector2d& c : cb.corners_px) corners.push_back(Vec(c));
    j["chessboard"] = {{"inner_cols", cb.inner_cols},
                       {"inner_rows", cb.inner_rows},
                       {"square_mm", cb.square_mm},
                       {"camera_from_board", PoseToJson(cb.camera_from_board)},
                       {"all_corners_in_image", cb.all_corners_in_image},
                       {"corners_px", corners}};
  }
  return j;
}

Expected<ViewTruth> ViewTruthFromJson(const json& j) {
  try {
    ViewTruth truth;
    auto camera = CameraModelFromJson(j.at("camera"));
    if (!camera.ok()) return camera.error();
    truth.camera = *camera;
    auto pose = PoseFromJson(j.at("camera_from_world"));
    if (!pose.ok()) return pose.error();
    truth.camera_from_world = *pose;
    auto light = ParseLightPreset(j.at("light").get<std::string>());
    if (!light.ok()) return light.error();
    truth.light = *light;
    for (const json& fj : j.at("flowers")) {
      FlowerViewTruth f;
      f.id = fj.at("id").get<int>();
      auto species = vision::ParseSpecies(fj.at("species").get<std::string>());
      if (!species.ok()) return species.error();
      f.species = *species;
      f.pistil_px = Vec2(fj.at("pistil_px"));
      f.centre_px = Vec2(fj.at("centre_px"));
      f.orientation_deg = fj.at("orientation_deg").get<double>();
      f.arrow_length_px = fj.at("arrow_length_px").get<double>();
      f.tilt_deg = fj.at("tilt_deg").get<double>();
      f.visible_pixels = fj.at("visible_pixels").get<int>();
      f.unoccluded_pixels = fj.at("unoccluded_pixels").get<int>();
      f.visible_fraction = fj.at("visible_fraction").get<double>();
      f.pistil_in_image = fj.at("pistil_in_image").get<bool>();
      f.pistil_visible = fj.at("pistil_visible").get<bool>();
      const json& b = fj.at("bbox");
      f.bbox = cv::Rect(b.at(0).get<int>(), b.at(1).get<int>(), b.at(2).get<int>(), b.at(3).get<int>());
      f.pistil_in_world = Vec3(fj.at("pistil_in_world_mm"));
      f.ring_centre_in_world = Vec3(fj.at("ring_centre_in_world_mm"));
      f.axis_in_world = Vec3(fj.at("axis_in_world"));
      f.pistil_in_camera = Vec3(fj.at("pistil_in_camera_mm"));
      f.ring_centre_in_camera = Vec3(fj.at("ring_centre_in_camera_mm"));
      f.axis_in_camera = Vec3(fj.at("axis_in_camera"));
      f.petal_radius_mm = fj.at("petal_radius_mm").get<double>();
      f.ring_offset_mm = fj.at("ring_offset_mm").get<double>();
      if (fj.contains("stamen_visible_pixels")) {
        f.stamen_visible_pixels = fj.at("stamen_visible_pixels").get<int>();
        if (!fj.at("stamen_centroid_px").is_null()) f.stamen_centroid_px = Vec2(fj.at("stamen_centroid_px"));
      }
      truth.flowers.push_back(f);
    }
    if (j.contains("chessboard")) {
      const json& cj = j.at("chessboard");
      ChessboardViewTruth cb;
      cb.inner_cols = cj.at("inner_cols").get<int>();
      cb.inner_rows = cj.at("inner_rows").get<int>();
      cb.square_mm = cj.at("square_mm").get<double>();
      auto board_pose = PoseFromJson(cj.at("camera_from_board"));
      if (!board_pose.ok()) return board_pose.error();
      cb.camera_from_board = *board_pose;
      cb.all_corners_in_image = cj.at("all_corners_in_image").get<bool>();
      for (const json& c : cj.at("corners_px")) cb.corners_px.push_back(Vec2(c));
      truth.chessboard = cb;
    }
    return truth;
  } catch (const json::exception& e) {
    return MakeError(ErrorCode::kParseError, std::string("truth JSON: ") + e.what());
  }
}

json ConditionsToJson(const World& world) {
  const Lighting& l = world.lighting;
  const Imaging& m = world.imaging;
  return {{"light",
           {{"preset", LightPresetName(l.preset)},
            {"direction_to_sun_in_world", Vec(l.direction_to_sun_in_world)},
            {"sun", RgbJson(l.sun)},
            {"sky", RgbJson(l.sky)},
            {"ground_bounce", RgbJson(l.ground_bounce)},
            {"shadow_softness_mm", l.shadow_softness_mm},
            {"translucency", l.translucency}}},
          {"imaging",
           {{"exposure", m.exposure},
            {"color_temperature_k", m.color_temperature_k},
            {"read_noise_dn", m.read_noise_dn},
            {"shot_noise", m.shot_noise},
            {"lens_blur_px", m.lens_blur_px},
            {"focus_distance_mm", m.focus_distance_mm},
            {"defocus_px", m.defocus_px},
            {"motion_blur_px", m.motion_blur_px},
            {"motion_angle_deg", m.motion_angle_deg},
            {"vignetting", m.vignetting},
            {"haze", m.haze}}}};
}

}  // namespace anthesis::robot::sim
