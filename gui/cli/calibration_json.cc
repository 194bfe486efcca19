#include "gui/cli/calibration_json.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace anthesis::cli {

using nlohmann::json;
namespace cal = anthesis::calibration;

namespace {

// NaN and infinity become null (JSON has no NaN).
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json Matrix(const cv::Mat& m) {
  json rows = json::array();
  cv::Mat d;
  m.convertTo(d, CV_64F);
  for (int r = 0; r < d.rows; ++r) {
    json row = json::array();
    for (int c = 0; c < d.cols; ++c) row.push_back(Number(d.at<double>(r, c)));
    rows.push_back(row);
  }
  return rows;
}

json PoseJson(const Rigid3& pose) {
  const Eigen::AngleAxisd aa(pose.rotation);
  const Eigen::Vector3d r = aa.axis() * aa.angle() * 180.0 / M_PI;
  return {{"rotation_deg", {r.x(), r.y(), r.z()}},
          {"translation_mm", {pose.translation.x(), pose.translation.y(), pose.translation.z()}}};
}

}  // namespace

double FieldOfViewDeg(const cal::CameraModel& camera, bool horizontal) {
  if (camera.width <= 0 || camera.height <= 0) return std::nan("");
  const Eigen::Vector2d a = horizontal ? Eigen::Vector2d(-0.5, camera.cy) : Eigen::Vector2d(camera.cx, -0.5);
  const Eigen::Vector2d b =
      horizontal ? Eigen::Vector2d(camera.width - 0.5, camera.cy) : Eigen::Vector2d(camera.cx, camera.height - 0.5);
  const Eigen::Vector3d ra = camera.PixelRay(a);
  const Eigen::Vector3d rb = camera.PixelRay(b);
  return std::acos(std::clamp(ra.dot(rb), -1.0, 1.0)) * 180.0 / M_PI;
}

json CameraJson(const cal::CameraModel& camera) {
  json distortion = json::object();
  const std::vector<std::string> names = cal::IntrinsicNames(camera.lens);
  for (size_t i = 0; i < camera.distortion.size(); ++i) distortion[names[i + 4]] = Number(camera.distortion[i]);
  json out = {{"model", cal::LensModelName(camera.lens)},
              {"image_width", camera.width},
              {"image_height", camera.height},
              {"fx", Number(camera.fx)},
              {"fy", Number(camera.fy)},
              {"cx", Number(camera.cx)},
              {"cy", Number(camera.cy)},
              {"distortion", distortion}};
  out["hfov_deg"] = Number(FieldOfViewDeg(camera, true));
  out["vfov_deg"] = Number(FieldOfViewDeg(camera, false));
  return out;
}

json ParametersJson(const std::vector<cal::ParameterEstimate>& parameters) {
  json out = json::object();
  for (const cal::ParameterEstimate& p : parameters) out[p.name] = {{"value", Number(p.value)}, {"std_dev", Number(p.std_dev)}};
  return out;
}

json CameraReportJson(const cal::CameraReport& report, const std::map<int, json>& view_extras) {
  const cal::MonoCalibration& c = report.calibration;
  json out = {{"model", cal::LensModelName(c.camera.lens)},
              {"image_width", c.camera.width},
              {"image_height", c.camera.height},
              {"rms_px", Number(c.rms_px)},
              {"rms_all_px", Number(c.rms_all_px)},
              {"heldout_rms_px", report.cross_validation ? Number(report.cross_validation->heldout_rms_px) : json(nullptr)},
              {"folds", report.cross_validation ? report.cross_validation->folds : 0},
              {"residual_sigma_px", Number(c.residual_sigma_px)},
              {"initial_rms_px", Number(c.initial_rms_px)},
              {"initial_method", c.initial_method},
              {"views_used", c.views.size()},
              {"corners_used", c.corners_used},
              {"corners_rejected", c.corners_rejected},
              {"intrinsics", ParametersJson(c.intrinsics)},
              {"camera", CameraJson(c.camera)},
              {"solve_ms", Number(c.solve_ms)}};
  if (!c.covariance_note.empty()) out["covariance_note"] = c.covariance_note;

  std::map<int, const cal::HeldOutView*> heldout;
  if (report.cross_validation) {
    for (const cal::HeldOutView& h : report.cross_validation->views) heldout[h.input_index] = &h;
  }
  std::map<int, const cal::ViewRemovalEffect*> removal;
  for (const cal::ViewRemovalEffect& e : report.view_removal) removal[e.input_index] = &e;
  json views = json::array();
  for (const cal::ViewResidual* v : cal::WorstViewsFirst(c)) {
    json view = {{"name", v->name},
                 {"index", v->input_index},
                 {"rms_px", Number(v->rms_px)},
                 {"max_px", Number(v->max_px)},
                 {"corners", v->corner_count},
                 {"inliers", v->inlier_count},
                 {"board_distance_mm", Number(v->camera_from_board.translation.norm())},
                 {"camera_from_board", PoseJson(v->camera_from_board)}};
    const auto h = heldout.find(v->input_index);
    view["heldout_rms_px"] = h != heldout.end() ? Number(h->second->rms_px) : json(nullptr);
    const auto e = removal.find(v->input_index);
    view["removal_shift_sigmas"] = e != removal.end() ? Number(e->second->shift_sigmas) : json(nullptr);
    view["removal_rms_change_px"] = e != removal.end() ? Number(e->second->rms_change_px) : json(nullptr);
    const auto extra = view_extras.find(v->input_index);
    if (extra != view_extras.end()) view.update(extra->second);
    views.push_back(view);
  }
  out["per_view"] = views;
  if (report.uncertainty) {
    const cal::UncertaintyMap& u = *report.uncertainty;
    json grid = json::array();
    for (int r = 0; r < u.std_px.rows; ++r) {
      json row = json::array();
      for (int col = 0; col < u.std_px.cols; ++col) row.push_back(std::round(u.std_px.at<double>(r, col) * 1e4) / 1e4);
      grid.push_back(row);
    }
    out["uncertainty"] = {{"working_distance_mm", u.working_distance},
                          {"cell_px", u.cell_px},
                          {"centre_px", Number(u.centre_px)},
                          {"mean_px", Number(u.mean_px)},
                          {"max_px", Number(u.max_px)},
                          {"grid_px", grid}};
  } else {
    out["uncertainty"] = nullptr;
  }
  if (report.opencv) {
    out["opencv_same_corners"] = {{"rms_px", Number(report.opencv->rms_px)},
                                  {"heldout_rms_px", Number(report.opencv->heldout_rms_px)},
                                  {"camera", CameraJson(report.opencv->camera)}};
  } else {
    out["opencv_same_corners"] = nullptr;
  }
  out["notes"] = report.notes;
  return out;
}

json StereoJson(const cal::StereoCalibration& s) {
  json pose = json::object();
  for (const cal::ParameterEstimate& p : s.pose) {
    const std::string key = p.name.rfind("_deg") != std::string::npos ? p.name : p.name + "_mm";
    pose[key] = {{"value", Number(p.value)}, {"std_dev", Number(p.std_dev)}};
  }
  json pairs = json::array();
  for (const cal::PairResidual& p : s.pairs) {
    pairs.push_back({{"name", p.name}, {"index", p.input_index}, {"left_rms_px", Number(p.left_rms_px)},
                     {"right_rms_px", Number(p.right_rms_px)}});
  }
  json rejected = json::array();
  for (const cal::RejectedView& r : s.rejected_pairs) rejected.push_back({{"name", r.name}, {"index", r.input_index}, {"reason", r.reason}});
  const Eigen::Matrix3d r = s.right_from_left.RotationMatrix();
  json rotation = json::array();
  for (int i = 0; i < 3; ++i) rotation.push_back({r(i, 0), r(i, 1), r(i, 2)});
  json out = {{"pairs_used", s.pairs_used},
              {"rms_px", Number(s.rms_px)},
              {"opencv_stereo_rms_px", Number(s.opencv_rms_px)},
              {"right_from_left", pose},
              {"rotation_matrix", rotation},
              {"translation_mm", {s.right_from_left.translation.x(), s.right_from_left.translation.y(), s.right_from_left.translation.z()}},
              {"epipolar_error_px",
               {{"median", Number(s.epipolar.median_px)},
                {"mean", Number(s.epipolar.mean_px)},
                {"rms", Number(s.epipolar.rms_px)},
                {"p95", Number(s.epipolar.p95_px)},
                {"max", Number(s.epipolar.max_px)},
                {"points", s.epipolar.points}}},
              {"left_camera", CameraJson(s.left)},
              {"right_camera", CameraJson(s.right)},
              {"left_intrinsics", ParametersJson(s.left_intrinsics)},
              {"right_intrinsics", ParametersJson(s.right_intrinsics)},
              {"rectification", {{"R1", Matrix(s.rectification.r1)}, {"R2", Matrix(s.rectification.r2)},
                                 {"P1", Matrix(s.rectification.p1)}, {"P2", Matrix(s.rectification.p2)}, {"Q", Matrix(s.rectification.q)}}},
              {"per_pair", pairs},
              {"rejected_pairs", rejected},
              {"solve_ms", Number(s.solve_ms)}};
  if (!s.covariance_note.empty()) out["covariance_note"] = s.covariance_note;
  return out;
}

json CalibrationFileJson(const cal::CalibrationFile& file) {
  json out = {{"format", cal::CalibrationFileFormatName(file.format)},
              {"layout", file.layout},
              {"image_size_known", file.image_size_known}};
  out["camera"] = file.camera ? CameraJson(*file.camera) : json(nullptr);
  out["right"] = file.right ? CameraJson(*file.right) : json(nullptr);
  if (file.right_from_left) {
    json pose = PoseJson(*file.right_from_left);
    pose["baseline_mm"] = file.right_from_left->translation.norm();
    const Eigen::Matrix3d r = file.right_from_left->RotationMatrix();
    json rotation = json::array();
    for (int i = 0; i < 3; ++i) rotation.push_back({r(i, 0), r(i, 1), r(i, 2)});
    pose["rotation_matrix"] = rotation;
    out["right_from_left"] = pose;
  } else {
    out["right_from_left"] = nullptr;
  }
  if (file.rectification) {
    out["rectification"] = {{"R1", Matrix(file.rectification->r1)}, {"R2", Matrix(file.rectification->r2)},
                            {"P1", Matrix(file.rectification->p1)}, {"P2", Matrix(file.rectification->p2)}};
  } else {
    out["rectification"] = nullptr;
  }
  if (file.ros_projection) out["ros_projection_matrix"] = Matrix(cv::Mat(*file.ros_projection));
  if (file.ros_rectification) out["ros_rectification_matrix"] = Matrix(cv::Mat(*file.ros_rectification));
  if (!file.camera_name.empty()) out["camera_name"] = file.camera_name;
  out["rms_px"] = Number(file.rms_px);
  if (!file.camera_std_dev.empty() && file.camera) {
    json sd = json::object();
    const std::vector<std::string> names = cal::IntrinsicNames(file.camera->lens);
    for (size_t i = 0; i < std::min(names.size(), file.camera_std_dev.size()); ++i) sd[names[i]] = Number(file.camera_std_dev[i]);
    out["camera_std_dev"] = sd;
  }
  return out;
}

}  // namespace anthesis::cli
