#include "gui/cli/locate_eval.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"
#include "robot/sim/stereo_views.h"

namespace anthesis::cli {

namespace sim = robot::sim;
using vision::DetectionResult;
using vision::FlowerDetection;
using vision::LocateStatus;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The detections a perfect 2D stage would make: true key points, outlines from the instance
// mask, the true tilt.
DetectionResult TruthDetections(const sim::RenderedView& view) {
  DetectionResult d;
  d.mask = view.instance_mask > 0;
  d.stamen_mask = view.part_mask == static_cast<uint8_t>(sim::Part::kStamen);
  for (const sim::FlowerViewTruth& t : view.truth.flowers) {
    if (t.visible_pixels < 50) continue;
    const cv::Mat mask = view.instance_mask == t.id;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    if (contours.empty()) continue;
    const auto largest = std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
      return cv::contourArea(a) < cv::contourArea(b);
    });
    FlowerDetection f;
    f.id = t.id;
    f.bbox = cv::boundingRect(*largest);
    f.area_px = t.visible_pixels;
    f.pistil = cv::Point2d(t.pistil_px.x(), t.pistil_px.y());
    f.pistil_found = t.pistil_visible;
    f.ellipse.centre = cv::Point2d(t.centre_px.x(), t.centre_px.y());
    if (largest->size() >= 5) {
      const cv::RotatedRect e = cv::fitEllipse(*largest);
      f.ellipse.semi_major_px = 0.5 * std::max(e.size.width, e.size.height);
      f.ellipse.semi_minor_px = 0.5 * std::min(e.size.width, e.size.height);
    }
    f.tilt_deg = t.tilt_deg;
    f.score = 1.0;
    f.contour = *largest;
    if (t.species == vision::Species::kChrysanthemum && t.stamen_visible_pixels > 0) {
      f.stamen_centroid = cv::Point2d(t.stamen_centroid_px.x(), t.stamen_centroid_px.y());
      f.stamen_area_px = t.stamen_visible_pixels;
    }
    d.flowers.push_back(f);
  }
  return d;
}

int IdAt(const cv::Mat& instance_mask, const cv::Point2d& p) {
  const int x = static_cast<int>(std::lround(p.x));
  const int y = static_cast<int>(std::lround(p.y));
  if (x < 0 || y < 0 || x >= instance_mask.cols || y >= instance_mask.rows) return 0;
  return instance_mask.at<uint16_t>(y, x);
}

// The true flower a detection belongs to: the one under its key point, its ellipse centre, or
// most of its outline's inside.
int TrueIdOf(const FlowerDetection& f, const cv::Mat& instance_mask) {
  if (f.stamen_centroid) {
    if (const int id = IdAt(instance_mask, *f.stamen_centroid)) return id;
  }
  if (const int id = IdAt(instance_mask, f.pistil)) return id;
  if (const int id = IdAt(instance_mask, f.ellipse.centre)) return id;
  if (f.contour.size() < 3) return 0;
  cv::Mat inside(instance_mask.size(), CV_8UC1, cv::Scalar(0));
  cv::drawContours(inside, std::vector<std::vector<cv::Point>>{f.contour}, 0, cv::Scalar(255), cv::FILLED);
  std::map<int, int> votes;
  for (int y = f.bbox.y; y < f.bbox.br().y && y < inside.rows; ++y) {
    for (int x = f.bbox.x; x < f.bbox.br().x && x < inside.cols; ++x) {
      if (x >= 0 && y >= 0 && inside.at<uint8_t>(y, x) != 0 && instance_mask.at<uint16_t>(y, x) != 0) {
        ++votes[instance_mask.at<uint16_t>(y, x)];
      }
    }
  }
  int best = 0;
  int best_votes = 0;
  for (const auto& [id, n] : votes) {
    if (n > best_votes) {
      best = id;
      best_votes = n;
    }
  }
  return best;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi;
}

const sim::FlowerViewTruth* FindTruth(const sim::ViewTruth& truth, int id) {
  for (const auto& t : truth.flowers) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

// Bit for bit, NaN equal to NaN.
bool Same(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  for (int i = 0; i < 3; ++i) {
    if (!(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i])))) return false;
  }
  return true;
}

// Locates the flowers of one rendered pair from one key-point source and scores them.
Status EvaluatePair(vision::FlowerLocator& locator, const vision::LocatorOptions& lo, const sim::RenderedView& first,
                    const sim::RenderedView& second, bool binocular, bool truth, const sim::SceneOptions& scene,
                    uint64_t seed, LocateRun& run) {
  const auto cpu_ms = [](std::clock_t a, std::clock_t b) { return 1000.0 * static_cast<double>(b - a) / CLOCKS_PER_SEC; };
  DetectionResult d1;
  DetectionResult d2;
  double detect_ms = 0.0;
  double total_ms = 0.0;
  double total_cpu_ms = 0.0;
  std::optional<vision::LocateResult> one_call;
  if (truth) {
    d1 = TruthDetections(first);
    if (binocular) d2 = TruthDetections(second);
  } else {
    // What a user's call takes, detection included (two-view: the first view's detection and
    // the pair's rectification overlap on the two cores; binocular: both views' detections).
    const std::clock_t cpu_start = std::clock();
    auto located = binocular ? locator.LocateBinocular(first.image, second.image, &d1, &d2)
                             : locator.LocateTwoView(first.image, second.image, &d1);
    if (!located.ok()) return located.error();
    total_cpu_ms = cpu_ms(cpu_start, std::clock());
    detect_ms = located->timings.detect_ms;
    total_ms = located->timings.total_ms;
    one_call = std::move(*located);
  }
  // The stereo stage alone, on those detections.
  const std::clock_t cpu_stereo = std::clock();
  auto located = binocular ? locator.LocateBinocular(first.image, second.image, d1, d2)
                           : locator.LocateTwoView(first.image, second.image, d1);
  if (!located.ok()) return located.error();
  const double stereo_cpu_ms = cpu_ms(cpu_stereo, std::clock());
  if (truth) {
    total_ms = located->timings.total_ms;
    total_cpu_ms = stereo_cpu_ms;
  } else {
    // Both paths must locate the same flowers in the same places.
    bool same = one_call->flowers.size() == located->flowers.size();
    for (size_t i = 0; same && i < located->flowers.size(); ++i) {
      const vision::LocatedFlower& a = one_call->flowers[i];
      const vision::LocatedFlower& b = located->flowers[i];
      same = a.status == b.status && a.id == b.id &&
             (a.status != LocateStatus::kLocated || (Same(a.pistil_mm, b.pistil_mm) && Same(a.growth_axis, b.growth_axis)));
    }
    if (!same) {
      return MakeError(ErrorCode::kInternal, "seed " + std::to_string(seed) +
                                                 ": locating with detection in one call and on the detections made "
                                                 "gave different flowers");
    }
  }
  run.stereo_ms.push_back(located->timings.StereoMs());
  run.detect_ms.push_back(detect_ms);
  run.rectify_ms.push_back(located->timings.rectify_ms);
  run.disparity_ms.push_back(located->timings.disparity_ms);
  run.locate_ms.push_back(located->timings.locate_ms);
  run.total_ms.push_back(total_ms);
  run.stereo_cpu_ms.push_back(stereo_cpu_ms);
  run.total_cpu_ms.push_back(total_cpu_ms);

  // Which true flower each detection is.
  // (True key points carry their flower's id.)
  // Binocular flowers only the right view's detector found (guided matching) come after the
  // left detections: their true flower is the one under their left pistil.
  std::vector<int> left_truth(located->flowers.size(), 0);
  for (size_t i = 0; i < located->flowers.size(); ++i) {
    if (i < d1.flowers.size()) {
      left_truth[i] = truth ? d1.flowers[i].id : TrueIdOf(d1.flowers[i], first.instance_mask);
    } else if (located->flowers[i].pistil_px.allFinite()) {
      const Eigen::Vector2d& p = located->flowers[i].pistil_px;
      left_truth[i] = IdAt(first.instance_mask, cv::Point2d(p.x(), p.y()));
    }
  }
  std::map<int, int> right_truth_by_id;
  for (const FlowerDetection& f : d2.flowers) {
    right_truth_by_id[f.id] = truth ? f.id : TrueIdOf(f, second.instance_mask);
  }
  // The true flower of a located flower's partner: its right detection's, or for a guided
  // match onto a flower the right detector missed, the one under the partner point.
  auto right_truth_of = [&](const vision::LocatedFlower& lf) {
    if (lf.right_id >= 0) return right_truth_by_id[lf.right_id];
    if (!lf.right_px.allFinite()) return 0;
    return IdAt(second.instance_mask, cv::Point2d(lf.right_px.x(), lf.right_px.y()));
  };
  if (binocular) {
    for (size_t i = 0; i < located->flowers.size(); ++i) {
      const auto& lf = located->flowers[i];
      if (lf.status == LocateStatus::kLocated && right_truth_of(lf) != left_truth[i]) {
        ++run.false_matches;
        if (lf.match_method == vision::MatchMethod::kGuided) ++run.false_guided_matches;
      }
    }
  }

  for (const sim::FlowerViewTruth& t : first.truth.flowers) {
    FlowerOutcome out;
    out.seed = seed;
    out.flower_id = t.id;
    out.depth_true_mm = t.pistil_in_camera.z();
    out.tilt_true_deg = t.tilt_deg;
    out.visible_fraction = t.visible_fraction;
    const bool in_range = out.depth_true_mm >= scene.depth_min_mm - 1.0 && out.depth_true_mm <= scene.depth_max_mm + 1.0;
    if (binocular) {
      const sim::FlowerViewTruth* r = FindTruth(second.truth, t.id);
      out.eligible = in_range && t.visible_fraction >= 0.5 && t.stamen_visible_pixels >= 15 && r != nullptr &&
                     r->visible_fraction >= 0.5 && r->stamen_visible_pixels >= 15;
    } else {
      // Both views must see the pistil: the second one may have lost a flower at the edge.
      const sim::FlowerViewTruth* s2 = FindTruth(second.truth, t.id);
      out.eligible = in_range && t.visible_fraction >= 0.5 && t.pistil_visible && s2 != nullptr &&
                     s2->pistil_in_image && s2->pistil_visible;
    }
    // The detection of this flower (the located one if several).
    int index = -1;
    for (size_t i = 0; i < located->flowers.size(); ++i) {
      if (left_truth[i] != t.id) continue;
      if (index < 0 || (located->flowers[i].status == LocateStatus::kLocated &&
                        located->flowers[index].status != LocateStatus::kLocated)) {
        index = static_cast<int>(i);
      }
    }
    bool right_detected = false;
    for (const auto& [id, truth_id] : right_truth_by_id) right_detected = right_detected || truth_id == t.id;
    bool left_detected = false;
    for (size_t i = 0; i < d1.flowers.size(); ++i) left_detected = left_detected || left_truth[i] == t.id;
    out.detected_left = left_detected;
    out.detected_right = right_detected;
    out.detected = left_detected && (right_detected || !binocular);
    if (index >= 0) {
      const vision::LocatedFlower& lf = located->flowers[index];
      out.status = lf.status;
      out.reason = lf.reason;
      out.match_method = vision::MatchMethodName(lf.match_method);
      const Eigen::Vector2d truth_px = binocular && t.stamen_visible_pixels > 0 ? t.stamen_centroid_px : t.pistil_px;
      out.pistil_px_error = (lf.pistil_px - truth_px).norm();
      if (lf.status == LocateStatus::kLocated) {
        out.correct_match = !binocular || right_truth_of(lf) == t.id;
        out.error_mm = lf.pistil_mm - t.pistil_in_camera;
        out.depth_sigma_mm = lf.depth_sigma_mm;
        out.axis_source = vision::AxisSourceName(lf.axis_source);
        if (lf.growth_axis.allFinite()) out.axis_error_deg = AngleDeg(lf.growth_axis, t.axis_in_camera);
        out.success = out.correct_match && std::abs(out.error_mm.x()) < 3.0 && std::abs(out.error_mm.y()) < 3.0 &&
                      std::abs(out.error_mm.z()) < 10.0;
      }
    }
    run.flowers.push_back(out);
  }
  return Status::Ok();
}

}  // namespace

Status LocateEvalOptions::Validate() const {
  if (scenes < 1 || scenes > 100000) return MakeError(ErrorCode::kInvalidArgument, "scenes must be in 1..100000");
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  if (!motion_in_camera_mm.allFinite() || motion_in_camera_mm.norm() < 1e-6) {
    return MakeError(ErrorCode::kInvalidArgument, "camera motion must be finite and non-zero");
  }
  if (!(std::isfinite(baseline_mm) && baseline_mm > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "baseline must be > 0 mm");
  if (!(depth_min_mm >= 0.0 && (depth_max_mm == 0.0 || depth_max_mm > depth_min_mm))) {
    return MakeError(ErrorCode::kInvalidArgument, "depth range must satisfy 0 <= min < max");
  }
  return Status::Ok();
}

Expected<LocateEvalResult> RunLocateEval(const LocateEvalOptions& o, const Progress& progress) {
  ANTHESIS_RETURN_IF_ERROR(o.Validate());
  const bool binocular = o.species == vision::Species::kChrysanthemum;
  sim::SceneOptions scene = sim::SceneOptions::ForSpecies(o.species);
  scene.camera = o.camera;
  if (o.depth_min_mm > 0.0) scene.depth_min_mm = o.depth_min_mm;
  if (o.depth_max_mm > 0.0) scene.depth_max_mm = o.depth_max_mm;
  if (!o.sensor_effects) {
    scene.sensor_noise = false;
    scene.blur = false;
  }
  sim::RenderOptions render_options;
  render_options.threads = o.threads;
  render_options.sensor_effects = o.sensor_effects;
  auto renderer = sim::SceneRenderer::Create(o.camera, render_options);
  if (!renderer.ok()) return renderer.error();

  auto stereo = binocular ? vision::RectifiedStereo::Create(o.camera, o.camera,
                                                            Rigid3(Eigen::Matrix3d::Identity(),
                                                                   Eigen::Vector3d(-o.baseline_mm, 0.0, 0.0)))
                          : vision::RectifiedStereo::FromMotion(o.camera, o.motion_in_camera_mm);
  if (!stereo.ok()) return stereo.error();
  vision::LocatorOptions lo = o.locator;
  lo.detector.species = o.species;
  lo.min_depth_mm = 0.7 * scene.depth_min_mm;
  lo.max_depth_mm = 1.3 * scene.depth_max_mm;
  auto locator = vision::FlowerLocator::Create(*stereo, lo);
  if (!locator.ok()) return locator.error();

  LocateEvalResult result;
  for (int k = 0; k < o.scenes; ++k) {
    if (progress.Cancelled()) return MakeError(ErrorCode::kCancelled, "cancelled");
    const uint64_t seed = o.first_seed + static_cast<uint64_t>(k);
    progress.Report(static_cast<double>(k) / o.scenes, "scene " + std::to_string(k + 1) + "/" + std::to_string(o.scenes));
    auto world = sim::GenerateWorld(scene, seed);
    if (!world.ok()) return world.error();
    const Rigid3 pose = world->framing_camera_from_world;
    auto pair = binocular ? sim::RenderBinocularPair(*renderer, *world, pose, o.baseline_mm)
                          : sim::RenderGantryPair(*renderer, *world, pose, pose.rotation.inverse() * o.motion_in_camera_mm);
    if (!pair.ok()) return pair.error();
    const sim::RenderedView& first = pair->first;
    const sim::RenderedView& second = pair->second;

    ++result.pairs;
    for (int source = 0; source < 2; ++source) {
      const bool truth = source == 1;
      if ((truth && !o.with_truth_keypoints) || (!truth && !o.with_detector)) continue;
      std::optional<LocateRun>& slot = truth ? result.truth : result.detector;
      if (!slot) slot = LocateRun{};
      ANTHESIS_RETURN_IF_ERROR(EvaluatePair(*locator, lo, first, second, binocular, truth, scene, seed, *slot));
    }
  }
  progress.Report(1.0, "done");
  return result;
}

LocateSummary Summarise(const LocateRun& r, double depth_min_mm, double depth_max_mm) {
  LocateSummary s;
  std::vector<double> axis_errors;
  double depth_error_sum = 0.0;
  int depth_errors = 0;
  int successes_detected = 0;
  int correct_detected = 0;
  for (const FlowerOutcome& f : r.flowers) {
    if (!f.eligible || f.depth_true_mm < depth_min_mm || f.depth_true_mm >= depth_max_mm) continue;
    ++s.eligible;
    s.detected += f.detected ? 1 : 0;
    // Guided matching locates flowers one view's detector missed: they count (the issue's
    // figures are over all eligible flowers); matching_rate_detected stays over the
    // flowers both detectors found.
    if (f.status != LocateStatus::kLocated) continue;
    ++s.located;
    if (f.match_method == "guided") ++s.guided;
    if (!f.detected) ++s.located_undetected;
    s.successes += f.success ? 1 : 0;
    s.correct_matches += f.correct_match ? 1 : 0;
    successes_detected += f.detected && f.success ? 1 : 0;
    correct_detected += f.detected && f.correct_match ? 1 : 0;
    if (std::isfinite(f.axis_error_deg)) axis_errors.push_back(f.axis_error_deg);
    if (f.correct_match && std::isfinite(f.error_mm.z())) {
      depth_error_sum += std::abs(f.error_mm.z());
      ++depth_errors;
    }
  }
  auto share = [](int a, int b) { return b > 0 ? static_cast<double>(a) / b : 0.0; };
  s.success_rate = share(s.successes, s.eligible);
  s.success_rate_detected = share(successes_detected, s.detected);
  s.matching_rate = share(s.correct_matches, s.eligible);
  s.matching_rate_detected = share(correct_detected, s.detected);
  if (!axis_errors.empty()) s.median_axis_error_deg = Median(axis_errors);
  if (depth_errors > 0) s.mean_abs_depth_error_mm = depth_error_sum / depth_errors;
  if (!r.stereo_ms.empty()) s.median_stereo_ms = Median(r.stereo_ms);
  if (!r.total_ms.empty()) s.median_total_ms = Median(r.total_ms);
  if (!r.stereo_cpu_ms.empty()) s.median_stereo_cpu_ms = Median(r.stereo_cpu_ms);
  if (!r.total_cpu_ms.empty()) s.median_total_cpu_ms = Median(r.total_cpu_ms);
  if (!r.detect_ms.empty()) {
    s.median_detect_ms = Median(r.detect_ms);
    s.median_rectify_ms = Median(r.rectify_ms);
    s.median_disparity_ms = Median(r.disparity_ms);
    s.median_locate_ms = Median(r.locate_ms);
  }
  return s;
}

}  // namespace anthesis::cli
