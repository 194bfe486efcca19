#include "gui/cli/vision_json.h"

#include <cmath>

namespace anthesis::cli {

using nlohmann::json;

json NumberOrNull(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

json PointJson(const cv::Point2d& p) { return json::array({p.x, p.y}); }

json TimingsJson(const vision::StageTimings& timings, double total_ms) {
  json j = json::object();
  for (const auto& t : timings) j[t.stage] = t.ms;
  j["total"] = total_ms >= 0.0 ? total_ms : vision::TotalMs(timings);
  return j;
}

namespace {

// The anchored outline model of a growth estimate (null when it did not run).
json AnchoredJson(const vision::GrowthAxis& g) {
  if (!g.anchored.valid) return nullptr;
  return {{"orientation_deg", NumberOrNull(g.anchored_deg)},
          {"tilt_deg", g.anchored.tilt_deg},
          {"radius_px", g.anchored.radius_px},
          {"centre_offset", g.anchored.centre_offset},
          {"cost", g.anchored.cost},
          {"opposite_cost", g.anchored.opposite_cost},
          {"inlier_share", g.anchored.inlier_share}};
}

}  // namespace

json GrowthJson(const vision::GrowthAxis& g) {
  if (!g.valid) return nullptr;
  json axis = nullptr;
  if (g.axis_in_camera) axis = json::array({(*g.axis_in_camera)[0], (*g.axis_in_camera)[1], (*g.axis_in_camera)[2]});
  return {{"orientation_deg", NumberOrNull(g.orientation_deg)},
          {"sigma_deg", g.sigma_deg},
          {"source", g.source},
          {"axis_deg", g.axis_deg},
          {"axis_sigma_deg", g.axis_sigma_deg},
          {"axis_ratio", g.axis_ratio},
          {"tilt_deg", g.tilt_deg},
          {"sign_confidence", g.sign_confidence},
          {"asymmetry", g.asymmetry},
          {"perspective", g.perspective},
          {"axis_in_camera", axis},
          {"anchored", AnchoredJson(g)}};
}

json FlowerJson(const vision::FlowerDetection& f, bool with_contour) {
  json j = {
      {"id", f.id},
      {"bbox", {f.bbox.x, f.bbox.y, f.bbox.width, f.bbox.height}},
      {"area_px", f.area_px},
      {"pistil", PointJson(f.pistil)},
      {"pistil_found", f.pistil_found},
      {"ellipse",
       {{"centre", PointJson(f.ellipse.centre)},
        {"axes", {f.ellipse.semi_major_px, f.ellipse.semi_minor_px}},
        {"angle_deg", f.ellipse.angle_deg}}},
      {"centre", PointJson(f.centre)},
      {"centre_source", f.centre_from_tips ? "petal_tips" : "ellipse"},
      {"orientation_deg", NumberOrNull(f.orientation_deg)},
      {"orientation_sigma_deg", NumberOrNull(f.pistil_found ? f.orientation_sigma_deg : NAN)},
      {"tilt_deg", f.tilt_deg},
      {"paper", {{"centre_b", PointJson(f.ellipse.centre)},
                 {"orientation_deg", NumberOrNull(f.paper_orientation_deg)},
                 {"tilt_deg", f.tilt_deg}}},
      {"growth", GrowthJson(f.growth)},
      {"score", f.score},
  };
  if (f.stamen_centroid) {
    j["stamen_centroid"] = PointJson(*f.stamen_centroid);
    j["stamen_area_px"] = f.stamen_area_px;
  }
  if (with_contour) {
    json contour = json::array();
    for (const auto& p : f.contour) contour.push_back({p.x, p.y});
    j["contour"] = std::move(contour);
  }
  return j;
}

json SegmentationJson(const vision::SegmentationResult& r) {
  const double flower_px = static_cast<double>(cv::countNonZero(r.mask));
  json j = {
      {"method", vision::SegmentationMethodName(r.method)},
      {"grey", vision::GreyTransformName(r.grey)},
      {"threshold", NumberOrNull(r.threshold)},
      {"flower_pixels", static_cast<int64_t>(flower_px)},
      {"flower_fraction", r.mask.total() > 0 ? flower_px / static_cast<double>(r.mask.total()) : 0.0},
      {"timings_ms", TimingsJson(r.timings)},
  };
  if (r.two_level) {
    const auto& t = *r.two_level;
    j["two_level"] = {{"lambda_a", t.lambda_a}, {"lambda_g", t.lambda_g}, {"mu1", t.mu1},
                      {"mu2", t.mu2},           {"mass_lower", t.mass_lower},
                      {"mass_upper", t.mass_upper}, {"global", t.global},
                      {"global_is", t.global_is_mu1 ? "mu1" : "mu2"}, {"dead_zone", r.dead_zone}};
  } else {
    j["two_level"] = nullptr;
  }
  if (!r.fcm_centres.empty()) {
    j["fcm"] = {{"centres", r.fcm_centres}, {"iterations", r.fcm_iterations}, {"converged", r.fcm_converged}};
  } else {
    j["fcm"] = nullptr;
  }
  return j;
}

}  // namespace anthesis::cli
