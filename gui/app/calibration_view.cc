#include "gui/app/calibration_view.h"

#include <cmath>
#include <exception>

#include <Eigen/Geometry>

#include "calibration/report_image.h"
#include "gui/app/view_json.h"

namespace anthesis::gui {

namespace {

nlohmann::json ReportJson(const calibration::CalibrationReport& report) {
  const calibration::CameraReport& left = report.left;
  const calibration::MonoCalibration& c = left.calibration;
  nlohmann::json j;
  j["rms_px"] = c.rms_px;
  j["views_used"] = c.views.size();
  j["views_rejected"] = c.rejected_views.size();
  j["corners_rejected"] = c.corners_rejected;
  j["lens"] = calibration::LensModelName(c.camera.lens);
  nlohmann::json intrinsics = nlohmann::json::object();
  for (const auto& p : c.intrinsics) intrinsics[p.name] = {{"value", p.value}, {"std_dev", Number(p.std_dev)}};
  j["intrinsics"] = intrinsics;
  j["heldout_rms_px"] = left.cross_validation ? Number(left.cross_validation->heldout_rms_px) : nlohmann::json(nullptr);
  j["opencv_rms_px"] = left.opencv ? Number(left.opencv->rms_px) : nlohmann::json(nullptr);
  if (left.uncertainty) {
    j["uncertainty"] = {{"centre_px", left.uncertainty->centre_px},
                        {"mean_px", left.uncertainty->mean_px},
                        {"max_px", left.uncertainty->max_px},
                        {"working_distance_mm", left.uncertainty->working_distance}};
  }
  j["notes"] = left.notes;
  j["total_ms"] = report.total_ms;
  return j;
}

// "view 12" -> 12; -1 for a name the session did not give.
int ViewIdOf(const std::string& name) {
  constexpr const char* kPrefix = "view ";
  if (name.rfind(kPrefix, 0) != 0) return -1;
  try {
    return std::stoi(name.substr(5));
  } catch (const std::exception&) {
    return -1;
  }
}

nlohmann::json Estimates(const std::vector<calibration::ParameterEstimate>& estimates) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& p : estimates) j[p.name] = {{"value", p.value}, {"std_dev", Number(p.std_dev)}};
  return j;
}

nlohmann::json StereoJson(const calibration::StereoCalibration& st) {
  const Eigen::Vector3d t = st.right_from_left.translation;
  const Eigen::AngleAxisd rotation(st.right_from_left.rotation);
  nlohmann::json j;
  j["baseline_mm"] = t.norm();
  j["translation_mm"] = {t.x(), t.y(), t.z()};
  j["rotation_deg"] = rotation.angle() * 180.0 / M_PI;
  j["pose"] = Estimates(st.pose);
  j["left_intrinsics"] = Estimates(st.left_intrinsics);
  j["right_intrinsics"] = Estimates(st.right_intrinsics);
  j["rms_px"] = st.rms_px;
  j["opencv_rms_px"] = st.opencv_rms_px;
  j["pairs_used"] = st.pairs_used;
  j["pairs_rejected"] = st.rejected_pairs.size();
  j["epipolar"] = {{"points", st.epipolar.points},   {"median_px", st.epipolar.median_px},
                   {"rms_px", st.epipolar.rms_px},   {"p95_px", st.epipolar.p95_px},
                   {"max_px", st.epipolar.max_px}};
  j["covariance_note"] = st.covariance_note;
  j["solve_ms"] = st.solve_ms;
  return j;
}

}  // namespace

void AdoptReport(CalibrationView& view, std::shared_ptr<const calibration::CalibrationReport> report) {
  view.report = std::move(report);
  view.view_rms_px.clear();
  view.view_effect_sigmas.clear();
  view.view_rejected.clear();
  view.pair_rms_px.clear();
  const calibration::CameraReport& left = view.report->left;
  if (const auto& st = view.report->stereo) {
    // A pair's error is the joint solution's, in both cameras; the worst pair stands out by
    // the larger of the two.
    for (const auto& p : st->pairs) {
      const int id = ViewIdOf(p.name);
      view.pair_rms_px[id] = {p.left_rms_px, p.right_rms_px};
      double worst = std::nan("");
      for (double v : {p.left_rms_px, p.right_rms_px}) {
        if (std::isfinite(v)) worst = std::isfinite(worst) ? std::max(worst, v) : v;
      }
      if (std::isfinite(worst)) view.view_rms_px[id] = worst;
    }
    for (const auto& r : st->rejected_pairs) view.view_rejected[ViewIdOf(r.name)] = r.reason;
  }
  if (!view.report->stereo) {
    for (const auto& v : left.calibration.views) view.view_rms_px[ViewIdOf(v.name)] = v.rms_px;
    for (const auto& r : left.calibration.rejected_views) view.view_rejected[ViewIdOf(r.name)] = r.reason;
  }
  for (const auto& e : left.view_removal) view.view_effect_sigmas[ViewIdOf(e.name)] = e.shift_sigmas;
  view.uncertainty_bgr.release();
  if (left.uncertainty && !left.uncertainty->std_px.empty()) {
    const cv::Size image(left.calibration.camera.width, left.calibration.camera.height);
    const double aspect = image.width > 0 ? static_cast<double>(image.height) / image.width : 0.75;
    view.uncertainty_bgr = calibration::ColourMap(left.uncertainty->std_px, cv::Size(320, static_cast<int>(320 * aspect)));
  }
  view.report_revision++;
}

nlohmann::json CalibrationView::ToJson() const {
  nlohmann::json j = {{"active", active},
                      {"board", board},
                      {"square_mm", square_mm},
                      {"model", model},
                      {"stereo", stereo},
                      {"auto_capture", auto_capture}};
  const CalibrationSnapshot* s = snapshot.get();
  j["frames_processed"] = s ? s->frames_processed : 0;
  j["board_found"] = s ? s->feedback.board_found : false;
  j["corners"] = s ? s->feedback.corners.size() : 0;
  j["decision"] = s ? calibration::CaptureDecisionName(s->feedback.decision) : "none";
  j["message"] = s ? s->feedback.message : "";
  j["preview_width"] = s ? s->preview_bgr.cols : 0;
  nlohmann::json views = nlohmann::json::array();
  if (s) {
    for (const auto& v : s->views) {
      nlohmann::json item = {{"id", v.id}, {"usable", v.quality.usable()}, {"tilt_deg", v.quality.tilt_deg}};
      auto rms = view_rms_px.find(v.id);
      item["rms_px"] = rms != view_rms_px.end() ? nlohmann::json(rms->second) : nlohmann::json(nullptr);
      auto effect = view_effect_sigmas.find(v.id);
      item["effect_sigmas"] = effect != view_effect_sigmas.end() ? Number(effect->second) : nlohmann::json(nullptr);
      auto rejected = view_rejected.find(v.id);
      if (rejected != view_rejected.end()) item["rejected"] = rejected->second;
      if (stereo) {
        auto pair = pair_rms_px.find(v.id);
        item["left_rms_px"] = pair != pair_rms_px.end() ? Number(pair->second.first) : nlohmann::json(nullptr);
        item["right_rms_px"] = pair != pair_rms_px.end() ? Number(pair->second.second) : nlohmann::json(nullptr);
        item["right_seen"] = v.right.has_value();
      }
      views.push_back(item);
    }
  }
  j["views"] = views;
  nlohmann::json bars = nlohmann::json::array();
  if (s) {
    for (const auto& b : s->coverage.bars) bars.push_back({{"name", b.name}, {"progress", b.progress}, {"min", b.min}, {"max", b.max}});
  }
  j["coverage"] = {{"bars", bars},
                   {"covered_fraction", s ? s->coverage.covered_fraction : 0.0},
                   {"hint", s ? s->coverage.hint.text : ""}};
  j["solve"] = {{"state", solve_state}, {"fraction", solve_fraction}, {"stage", solve_stage}, {"error", solve_error}};
  j["report"] = report ? ReportJson(*report) : nlohmann::json(nullptr);
  if (stereo) {
    j["right_found"] = s ? s->feedback.right_found : false;
    j["left_found"] = s ? s->feedback.left_found : false;
    j["right_corners"] = s ? s->feedback.right_corners.size() : 0;
    j["stereo_report"] = report && report->stereo ? StereoJson(*report->stereo) : nlohmann::json(nullptr);
    j["rectified"] = {{"width", s ? s->rectified_bgr.cols : 0},
                      {"sequence", s ? s->rectified_sequence : -1},
                      {"live_epipolar_rms_px", s ? Number(s->live_epipolar_rms_px) : nlohmann::json(nullptr)},
                      {"live_epipolar_max_px", s ? Number(s->live_epipolar_max_px) : nlohmann::json(nullptr)}};
  }
  j["report_revision"] = report_revision;
  j["saved"] = saved;
  return j;
}

}  // namespace anthesis::gui
