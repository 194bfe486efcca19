// `anthesis bench calib [--data DIR] [--json OUT] [--trials N]`: measures the calibration
// engine against its floors (issue 4) and against plain OpenCV on the same views:
//  - real stereo chessboard views (DIR/chessboard-stereo): RMS and held-out RMS, ours and plain
//    OpenCV's, std devs, rectified epipolar error;
//  - synthetic corners with known truth (20 views, 0.2 px): focal and principal point errors
//    over many trials (ours and plain OpenCV's on the same corners), and reported std devs
//    against the observed spread, for Paper C's narrow camera and a 64-degree one;
//  - rendered images with known truth: detection accuracy and the calibration from it, as
//    detected and with 0.2 px noise added to the detected corners;
//  - speed: detection per 640x480 view and the solve of 25 views.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <random>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calibration/base/timing.h"
#include "calibration/calibration_job.h"
#include "calibration/calibration_report.h"
#include "calibration/chessboard.h"
#include "calibration/mono_calibration.h"
#include "calibration/opencv_baseline.h"
#include "calibration/stereo_calibration.h"
#include "calibration/synthetic_views.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"
#include "robot/sim/chessboard_scene.h"
#include "robot/sim/renderer.h"

namespace anthesis::cli {

namespace fs = std::filesystem;
namespace cal = anthesis::calibration;
using nlohmann::json;

namespace {

constexpr const char* kCommand = "bench calib";

double CpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

json Stats(std::vector<double> v) {
  if (v.empty()) return nullptr;
  return {{"median", Median(v)}, {"mean", Mean(v)}, {"p95", Quantile(v, 0.95)}, {"max", *std::max_element(v.begin(), v.end())}, {"n", v.size()}};
}

double StdDev(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / std::max<size_t>(1, v.size() - 1));
}

// ---- Real stereo views ------------------------------------------------------------------

struct RealSide {
  std::vector<std::optional<cal::BoardObservation>> ours;   // per image
  std::vector<std::optional<cal::BoardObservation>> plain;  // per image
  std::vector<double> ours_ms;
  std::vector<double> plain_ms;
};

RealSide DetectReal(const fs::path& dir, const char* side, const cal::ChessboardSpec& board) {
  RealSide out;
  for (int i = 1;; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%s%02d.jpg", side, i);
    const fs::path path = dir / name;
    if (!fs::exists(path)) break;
    const cv::Mat image = OrFail(kCommand, ReadImage(path, ImageRead::kGray));
    const cal::ChessboardDetection ours = OrFail(kCommand, cal::DetectChessboard(image, board));
    const cal::ChessboardDetection plain = OrFail(kCommand, cal::PlainOpenCvDetect(image, board));
    out.ours_ms.push_back(ours.detection_ms);
    out.plain_ms.push_back(plain.detection_ms);
    out.ours.emplace_back();
    out.plain.emplace_back();
    if (ours.found) out.ours.back() = cal::BoardObservation::FromCorners(name, image.size(), ours.corners, board);
    if (plain.found) out.plain.back() = cal::BoardObservation::FromCorners(name, image.size(), plain.corners, board);
  }
  return out;
}

json StdDevsJson(const cal::MonoCalibration& c) {
  json out = json::object();
  for (const cal::ParameterEstimate& p : c.intrinsics) out[p.name] = {{"value", p.value}, {"std_dev", p.std_dev}};
  return out;
}

// Plain OpenCV stereo, as its stereo sample would: per-camera calibrateCamera on its corners,
// stereoCalibrate with those intrinsics, stereoRectify, undistortPoints onto the rectified rows.
json PlainOpenCvStereo(const std::vector<cal::BoardObservation>& left, const std::vector<cal::BoardObservation>& right) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> l;
  std::vector<std::vector<cv::Point2f>> r;
  for (size_t i = 0; i < left.size(); ++i) {
    object.push_back(cal::BoardPointsCv(left[i]));
    l.push_back(cal::CornersCv(left[i]));
    r.push_back(cal::CornersCv(right[i]));
  }
  const cv::Size size = left[0].image_size;
  cv::Mat k1, d1, k2, d2, rot, t, e, f;
  std::vector<cv::Mat> rv, tv;
  cv::calibrateCamera(object, l, size, k1, d1, rv, tv);
  cv::calibrateCamera(object, r, size, k2, d2, rv, tv);
  const double rms = cv::stereoCalibrate(object, l, r, k1, d1, k2, d2, size, rot, t, e, f, cv::CALIB_FIX_INTRINSIC);
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(k1, d1, k2, d2, size, rot, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0);
  std::vector<double> errors;
  for (size_t i = 0; i < l.size(); ++i) {
    std::vector<cv::Point2f> a, b;
    cv::undistortPoints(l[i], a, k1, d1, r1, p1);
    cv::undistortPoints(r[i], b, k2, d2, r2, p2);
    for (size_t c = 0; c < a.size(); ++c) errors.push_back(std::abs(a[c].y - b[c].y));
  }
  return {{"stereo_rms_px", rms}, {"pairs", left.size()}, {"epipolar_error_px", Stats(errors)}};
}

json BenchReal(const fs::path& dir) {
  const cal::ChessboardSpec board{9, 6, 1.0};
  json out;
  RealSide sides[2] = {DetectReal(dir, "left", board), DetectReal(dir, "right", board)};
  const char* names[2] = {"left", "right"};
  json detection;
  for (int s = 0; s < 2; ++s) {
    int ours_found = 0;
    int plain_found = 0;
    for (size_t i = 0; i < sides[s].ours.size(); ++i) {
      ours_found += sides[s].ours[i].has_value();
      plain_found += sides[s].plain[i].has_value();
    }
    detection[names[s]] = {{"images", sides[s].ours.size()},
                           {"ours_found", ours_found},
                           {"plain_found", plain_found},
                           {"ours_ms", Stats(sides[s].ours_ms)},
                           {"plain_ms", Stats(sides[s].plain_ms)}};
  }
  out["detection"] = detection;
  for (int s = 0; s < 2; ++s) {
    std::vector<cal::BoardObservation> ours_common, plain_common, ours_all;
    for (size_t i = 0; i < sides[s].ours.size(); ++i) {
      if (sides[s].ours[i]) ours_all.push_back(*sides[s].ours[i]);
      if (sides[s].ours[i] && sides[s].plain[i]) {
        ours_common.push_back(*sides[s].ours[i]);
        plain_common.push_back(*sides[s].plain[i]);
      }
    }
    json side;
    auto plain = cal::PlainOpenCvCalibration(plain_common, cal::LensModel::kPinhole5, 5);
    auto ours = cal::CalibrateMono(ours_common);
    auto cv = cal::CrossValidate(ours_common, cal::SolveOptions{}, 5);
    auto ours_everything = cal::CalibrateMono(ours_all);
    auto cv_everything = cal::CrossValidate(ours_all, cal::SolveOptions{}, 5);
    if (plain.ok() && ours.ok() && cv.ok()) {
      side = {{"views_same", ours_common.size()},
              {"plain_opencv", {{"rms_px", plain->rms_px}, {"heldout_rms_px", plain->heldout_rms_px}, {"fx", plain->camera.fx}}},
              {"ours", {{"rms_px", ours->rms_px},
                        {"rms_all_px", ours->rms_all_px},
                        {"heldout_rms_px", cv->heldout_rms_px},
                        {"outlier_corners", ours->corners_rejected},
                        {"intrinsics", StdDevsJson(*ours)}}}};
      side["targets"] = {{"rms_at_or_below_opencv", ours->rms_all_px <= plain->rms_px},
                         {"heldout_at_or_below_opencv", cv->heldout_rms_px <= plain->heldout_rms_px},
                         {"std_devs_reported", std::all_of(ours->intrinsics.begin(), ours->intrinsics.end(),
                                                           [](const auto& p) { return std::isfinite(p.std_dev); })}};
    } else {
      side["error"] = !plain.ok() ? plain.error().message : !ours.ok() ? ours.error().message : cv.error().message;
    }
    if (ours_everything.ok() && cv_everything.ok()) {
      side["ours_all_views_found"] = {{"views", ours_all.size()},
                                      {"rms_px", ours_everything->rms_px},
                                      {"heldout_rms_px", cv_everything->heldout_rms_px}};
    }
    out[names[s]] = side;
  }
  // Stereo.
  std::vector<cal::StereoPair> pairs;
  std::vector<cal::BoardObservation> plain_left, plain_right;
  for (size_t i = 0; i < std::min(sides[0].ours.size(), sides[1].ours.size()); ++i) {
    pairs.push_back({"pair " + std::to_string(i + 1), sides[0].ours[i], sides[1].ours[i]});
    if (sides[0].plain[i] && sides[1].plain[i]) {
      plain_left.push_back(*sides[0].plain[i]);
      plain_right.push_back(*sides[1].plain[i]);
    }
  }
  auto stereo = cal::CalibrateStereo(pairs);
  if (stereo.ok()) {
    json pose = json::object();
    for (const cal::ParameterEstimate& p : stereo->pose) pose[p.name] = {{"value", p.value}, {"std_dev", p.std_dev}};
    out["stereo"] = {{"pairs_used", stereo->pairs_used},
                     {"rms_px", stereo->rms_px},
                     {"opencv_start_rms_px", stereo->opencv_rms_px},
                     {"right_from_left", pose},
                     {"epipolar_error_px", {{"median", stereo->epipolar.median_px}, {"mean", stereo->epipolar.mean_px},
                                            {"p95", stereo->epipolar.p95_px}, {"max", stereo->epipolar.max_px},
                                            {"points", stereo->epipolar.points}}},
                     {"solve_ms", stereo->solve_ms}};
    out["stereo"]["targets"] = {{"epipolar_median_le_0.2px", stereo->epipolar.median_px <= 0.2}};
  } else {
    out["stereo"] = {{"error", stereo.error().message}};
  }
  if (plain_left.size() >= 3) {
    try {
      out["plain_opencv_stereo"] = PlainOpenCvStereo(plain_left, plain_right);
    } catch (const cv::Exception& e) {
      out["plain_opencv_stereo"] = {{"error", e.what()}};
    }
  }
  return out;
}

// ---- Synthetic corners --------------------------------------------------------------------

cal::CameraModel TruthCamera(cal::LensModel lens) {
  cal::CameraModel c = cal::CameraModel::PaperC();  // the simulated rig's camera
  c.lens = lens;
  if (lens == cal::LensModel::kPinhole8) c.distortion = {0.1, -0.2, 0.001, -0.002, 0.05, 0.02, -0.01, 0.005};
  if (lens == cal::LensModel::kFisheye) {
    c.fx = c.fy = 420.0;
    c.distortion = {0.05, -0.02, 0.004, -0.001};
  }
  return c;
}

// A camera with the real stereo views' geometry (640x512, about 64 x 53 degrees), for the
// floors on a typical machine-vision lens beside Paper C's narrow one (42 x 32 degrees).
cal::CameraModel WideTruthCamera() {
  cal::CameraModel c = cal::CameraModel::PaperC();
  c.width = 640;
  c.height = 512;
  c.fx = 516.0;
  c.fy = 516.3;
  c.cx = 318.4;
  c.cy = 255.7;
  c.distortion = {-0.06, 0.08, 0.0004, -0.0006, 0.05};
  return c;
}

struct Errors {
  std::vector<double> focal_rel;  // max(|dfx|/fx, |dfy|/fy)
  std::vector<double> pp_px;      // |(dcx, dcy)|
  std::vector<double> fx, fy, cx, cy;
  std::vector<double> sd_fx, sd_fy, sd_cx, sd_cy;
};

void Record(const cal::MonoCalibration& c, const cal::CameraModel& truth, Errors* e) {
  e->focal_rel.push_back(std::max(std::abs(c.camera.fx / truth.fx - 1), std::abs(c.camera.fy / truth.fy - 1)));
  e->pp_px.push_back(std::hypot(c.camera.cx - truth.cx, c.camera.cy - truth.cy));
  e->fx.push_back(c.camera.fx);
  e->fy.push_back(c.camera.fy);
  e->cx.push_back(c.camera.cx);
  e->cy.push_back(c.camera.cy);
  e->sd_fx.push_back(c.StdDev("fx"));
  e->sd_fy.push_back(c.StdDev("fy"));
  e->sd_cx.push_back(c.StdDev("cx"));
  e->sd_cy.push_back(c.StdDev("cy"));
}

double FractionAtMost(const std::vector<double>& v, double limit) {
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double x) { return x <= limit; })) / std::max<size_t>(1, v.size());
}

std::vector<double> Scaled(std::vector<double> v, double factor) {
  for (double& x : v) x *= factor;
  return v;
}

json Floors(const Errors& e) {
  return {{"trials", e.focal_rel.size()},
          {"focal_error_pct", Stats(Scaled(e.focal_rel, 100))},
          {"principal_point_error_px", Stats(e.pp_px)},
          {"fraction_focal_within_0.2pct", FractionAtMost(e.focal_rel, 0.002)},
          {"fraction_pp_within_1px", FractionAtMost(e.pp_px, 1.0)},
          {"reported_std_dev", {{"fx", Mean(e.sd_fx)}, {"fy", Mean(e.sd_fy)}, {"cx", Mean(e.sd_cx)}, {"cy", Mean(e.sd_cy)}}}};
}

json BenchSynthetic(int trials, ProgressBar* bar) {
  json out = json::object();
  const cal::ChessboardSpec board{9, 6, 25.0};
  const std::pair<std::string, cal::CameraModel> cameras[] = {{"pinhole5", TruthCamera(cal::LensModel::kPinhole5)},
                                                               {"pinhole8", TruthCamera(cal::LensModel::kPinhole8)},
                                                               {"fisheye", TruthCamera(cal::LensModel::kFisheye)},
                                                               {"pinhole5_64deg", WideTruthCamera()}};
  const int kinds = 2 * static_cast<int>(std::size(cameras));
  int step = 0;
  for (const auto& [key, truth] : cameras) {
    const cal::LensModel lens = truth.lens;
    cal::SolveOptions solve;
    solve.lens = lens;
    // (a) One scene, fresh noise each trial: the observed spread against the reported std devs.
    cal::SyntheticViewOptions options;
    options.view_count = 20;
    options.corner_noise_px = 0.2;
    options.seed = 101;
    auto scene = cal::MakeSyntheticViews(truth, board, options);
    if (!scene.ok()) continue;
    Errors same;
    for (int t = 0; t < trials; ++t) {
      bar->Update((step++) / (1.0 * kinds * trials), "synthetic " + key);
      auto c = cal::CalibrateMono(cal::ResampleNoise(*scene, 0.2, 1000 + t), solve);
      if (c.ok()) Record(*c, truth, &same);
    }
    json ratio = {{"fx", Mean(same.sd_fx) / StdDev(same.fx)},
                  {"fy", Mean(same.sd_fy) / StdDev(same.fy)},
                  {"cx", Mean(same.sd_cx) / StdDev(same.cx)},
                  {"cy", Mean(same.sd_cy) / StdDev(same.cy)}};
    bool within = true;
    for (auto& [k, v] : ratio.items()) within = within && v.get<double>() >= 1 / 1.5 && v.get<double>() <= 1.5;
    json fixed = Floors(same);
    fixed["observed_spread"] = {{"fx", StdDev(same.fx)}, {"fy", StdDev(same.fy)}, {"cx", StdDev(same.cx)}, {"cy", StdDev(same.cy)}};
    fixed["reported_over_observed"] = ratio;
    fixed["targets"] = {{"std_dev_within_factor_1.5", within}};
    // (b) A new scene every trial: the floors over varied view geometry, and plain OpenCV's
    // calibrateCamera on the same corners (is a miss the views' information or the solver?).
    Errors varied;
    Errors plain;
    for (int t = 0; t < trials; ++t) {
      bar->Update((step++) / (1.0 * kinds * trials), "synthetic " + key);
      cal::SyntheticViewOptions o = options;
      o.seed = 5000 + static_cast<uint64_t>(t);
      auto views = cal::MakeSyntheticViews(truth, board, o);
      if (!views.ok()) continue;
      std::vector<cal::BoardObservation> obs;
      for (const cal::SyntheticView& v : *views) obs.push_back(v.observation);
      auto c = cal::CalibrateMono(obs, solve);
      if (c.ok()) Record(*c, truth, &varied);
      auto p = cal::PlainOpenCvCalibration(obs, lens, 0);
      if (p.ok()) {
        plain.focal_rel.push_back(std::max(std::abs(p->camera.fx / truth.fx - 1), std::abs(p->camera.fy / truth.fy - 1)));
        plain.pp_px.push_back(std::hypot(p->camera.cx - truth.cx, p->camera.cy - truth.cy));
      }
    }
    json varied_json = Floors(varied);
    varied_json["plain_opencv_same_corners"] = {{"focal_error_pct", Stats(Scaled(plain.focal_rel, 100))},
                                                {"principal_point_error_px", Stats(plain.pp_px)},
                                                {"fraction_focal_within_0.2pct", FractionAtMost(plain.focal_rel, 0.002)},
                                                {"fraction_pp_within_1px", FractionAtMost(plain.pp_px, 1.0)}};
    out[key] = {{"camera", {{"width", truth.width}, {"height", truth.height}, {"fx", truth.fx}, {"fy", truth.fy},
                            {"cx", truth.cx}, {"cy", truth.cy}, {"lens", cal::LensModelName(lens)}}},
                {"fixed_scene", fixed},
                {"varied_scenes", varied_json}};
  }
  return out;
}

// ---- Rendered images ---------------------------------------------------------------------------

// Rendered images of a known camera, the corners our detector finds, and the calibration from
// them: as detected, and with 0.2 px of Gaussian noise added to every detected corner (the
// issue's noise level, well above what the detector leaves on clean renders).
json BenchRendered(const cal::CameraModel& truth, const std::string& label, int scenes, ProgressBar* bar) {
  const cal::ChessboardSpec board{9, 6, 25.0};
  Errors errors;
  Errors noisy_errors;
  std::mt19937_64 rng(4242);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<double> corner_errors;
  std::vector<double> detect_ms;
  int found = 0;
  int rendered = 0;
  for (int s = 0; s < scenes; ++s) {
    cal::SyntheticViewOptions options;
    options.view_count = 20;
    options.corner_noise_px = 0.0;
    options.seed = 300 + static_cast<uint64_t>(s);
    options.margin_px = 30;
    auto views = cal::MakeSyntheticViews(truth, board, options);
    if (!views.ok()) continue;
    std::vector<cal::BoardObservation> detected;
    for (size_t v = 0; v < views->size(); ++v) {
      bar->Update((s * 20.0 + v) / (20.0 * scenes), "rendered views " + label);
      cal::BoardRenderOptions render;
      render.blur_sigma_px = 0.8;
      render.noise_sigma = 2.0;
      render.seed = 17 + v + 100 * s;
      auto image = cal::RenderBoardImage(truth, board, (*views)[v].camera_from_board, render);
      if (!image.ok()) continue;
      ++rendered;
      auto d = cal::DetectChessboard(*image, board);
      if (!d.ok() || !d->found) continue;
      ++found;
      detect_ms.push_back(d->detection_ms);
      for (size_t c = 0; c < d->corners.size(); ++c) {
        corner_errors.push_back((Eigen::Vector2d(d->corners[c].x, d->corners[c].y) - (*views)[v].true_corners_px[c]).norm());
      }
      detected.push_back(cal::BoardObservation::FromCorners("rendered " + std::to_string(v + 1), image->size(), d->corners, board));
    }
    auto c = cal::CalibrateMono(detected);
    if (c.ok()) Record(*c, truth, &errors);
    std::vector<cal::BoardObservation> noisy = detected;
    for (cal::BoardObservation& o : noisy) {
      for (Eigen::Vector2d& px : o.corners_px) px += Eigen::Vector2d(noise(rng), noise(rng));
    }
    auto n = cal::CalibrateMono(noisy);
    if (n.ok()) Record(*n, truth, &noisy_errors);
  }
  double sum_sq = 0.0;
  for (double e : corner_errors) sum_sq += e * e;
  json out = Floors(errors);
  out["with_0.2px_corner_noise"] = Floors(noisy_errors);
  out["camera"] = {{"width", truth.width}, {"height", truth.height}, {"fx", truth.fx}, {"fy", truth.fy}, {"cx", truth.cx}, {"cy", truth.cy}};
  out["renderer"] = "calibration/synthetic_views (anti-aliased, blur 0.8 px, grey noise 2)";
  out["views_rendered"] = rendered;
  out["views_detected"] = found;
  out["corner_error_rms_px"] = corner_errors.empty() ? json(nullptr) : json(std::sqrt(sum_sq / corner_errors.size()));
  out["corner_error_px"] = Stats(corner_errors);
  return out;
}

// The scene renderer's chessboard views (robot/sim: ray-cast board in a lab with sensor
// noise), 20 views per scene, calibrated from the detected corners.
json BenchSimRendered(int scenes, ProgressBar* bar) {
  namespace sim = anthesis::robot::sim;
  const cal::CameraModel truth = cal::CameraModel::PaperC();
  auto renderer = sim::SceneRenderer::Create(truth);
  if (!renderer.ok()) return {{"error", renderer.error().message}};
  Errors errors;
  std::vector<double> corner_errors;
  std::vector<double> render_ms;
  int rendered = 0;
  int found = 0;
  for (int s = 0; s < scenes; ++s) {
    sim::ChessboardSceneOptions scene;
    auto world = sim::MakeChessboardWorld(scene, 900 + static_cast<uint64_t>(s));
    if (!world.ok()) return {{"error", world.error().message}};
    const cal::ChessboardSpec board{scene.inner_cols, scene.inner_rows, scene.square_mm};
    std::vector<cal::BoardObservation> detected;
    for (int v = 0; v < 20; ++v) {
      bar->Update((s * 20.0 + v) / (20.0 * scenes), "scene renderer views");
      auto pose = sim::SampleChessboardCameraPose(truth, *world->chessboard, {}, 1000 * s + v);
      if (!pose.ok()) continue;
      const Stopwatch timer;
      auto view = renderer->Render(*world, *pose);
      render_ms.push_back(timer.ElapsedMs());
      if (!view.ok() || !view->truth.chessboard) continue;
      ++rendered;
      auto d = cal::DetectChessboard(view->image, board);
      if (!d.ok() || !d->found) continue;
      ++found;
      const std::vector<Eigen::Vector2d>& truth_corners = view->truth.chessboard->corners_px;
      for (size_t c = 0; c < d->corners.size() && c < truth_corners.size(); ++c) {
        corner_errors.push_back((Eigen::Vector2d(d->corners[c].x, d->corners[c].y) - truth_corners[c]).norm());
      }
      detected.push_back(cal::BoardObservation::FromCorners("sim " + std::to_string(v + 1), view->image.size(), d->corners, board));
    }
    auto c = cal::CalibrateMono(detected);
    if (c.ok()) Record(*c, truth, &errors);
  }
  double sum_sq = 0.0;
  for (double e : corner_errors) sum_sq += e * e;
  json out = Floors(errors);
  out["renderer"] = "robot/sim SceneRenderer (sim-renderer-v1), MakeChessboardWorld + SampleChessboardCameraPose";
  out["views_rendered"] = rendered;
  out["views_detected"] = found;
  out["render_ms"] = Stats(render_ms);
  out["corner_error_rms_px"] = corner_errors.empty() ? json(nullptr) : json(std::sqrt(sum_sq / corner_errors.size()));
  out["corner_error_px"] = Stats(corner_errors);
  return out;
}

// ---- Speed ------------------------------------------------------------------------------------

json BenchSpeed(ProgressBar* bar) {
  const cal::ChessboardSpec board{9, 6, 25.0};
  const cal::CameraModel camera = cal::CameraModel::PaperC();
  cal::SyntheticViewOptions options;
  options.view_count = 25;
  options.corner_noise_px = 0.2;
  options.seed = 77;
  options.margin_px = 30;
  auto views = OrFail(kCommand, cal::MakeSyntheticViews(camera, board, options));
  std::vector<double> wall, cpu;
  int found = 0;
  for (size_t v = 0; v < 10; ++v) {
    bar->Update(v / 20.0, "speed: detection");
    const cv::Mat image = OrFail(kCommand, cal::RenderBoardImage(camera, board, views[v].camera_from_board));
    for (int repeat = 0; repeat < 3; ++repeat) {
      const double c0 = CpuMs();
      const Stopwatch timer;
      const cal::ChessboardDetection d = OrFail(kCommand, cal::DetectChessboard(image, board));
      wall.push_back(timer.ElapsedMs());
      cpu.push_back(CpuMs() - c0);
      found += d.found;
    }
  }
  std::vector<cal::BoardObservation> obs;
  for (const cal::SyntheticView& v : views) obs.push_back(v.observation);
  std::vector<double> solve_wall, solve_cpu;
  for (int r = 0; r < 5; ++r) {
    bar->Update(0.5 + r / 10.0, "speed: solve");
    const double c0 = CpuMs();
    const Stopwatch timer;
    auto c = cal::CalibrateMono(obs);
    solve_wall.push_back(timer.ElapsedMs());
    solve_cpu.push_back(CpuMs() - c0);
    if (!c.ok()) Fail(kCommand, c.error());
  }
  const Stopwatch job_timer;
  auto job = cal::RunMonoCalibration(obs, cal::CalibrationJobOptions{});
  const double job_ms = job_timer.ElapsedMs();
  return {{"detection_640x480_ms_wall", Stats(wall)},
          {"detection_640x480_ms_cpu", Stats(cpu)},
          {"detections_found", found},
          {"solve_25_views_ms_wall", Stats(solve_wall)},
          {"solve_25_views_ms_cpu", Stats(solve_cpu)},
          {"full_report_25_views_ms_wall", job_ms},
          {"targets", {{"detection_le_30ms", Median(wall) <= 30.0}, {"solve_le_1s", Median(solve_wall) <= 1000.0}}},
          {"note", "wall time on a shared 2-core machine; cpu is the whole process (OpenCV may use both cores)"}};
}

void Run(const std::string& data, const std::string& json_path, int trials, int scenes) {
  if (trials < 3 || trials > 10000) Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--trials must be 3..10000"));
  if (scenes < 1 || scenes > 1000) Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "--scenes must be 1..1000"));
  json out = {{"command", "bench calib"}, {"trials", trials}, {"rendered_scenes", scenes}};
  ProgressBar bar(kCommand);
  const fs::path real = fs::path(data) / "chessboard-stereo";
  if (!data.empty() && fs::is_directory(real)) {
    bar.Update(0.0, "real stereo views");
    out["real_chessboard_stereo"] = BenchReal(real);
  } else {
    out["real_chessboard_stereo"] = {{"skipped", "no " + real.string()}};
  }
  out["synthetic"] = BenchSynthetic(trials, &bar);
  out["rendered"] = BenchRendered(cal::CameraModel::PaperC(), "paper C", scenes, &bar);
  out["rendered_64deg"] = BenchRendered(WideTruthCamera(), "64 deg", scenes, &bar);
  out["scene_renderer"] = BenchSimRendered(scenes, &bar);
  out["speed"] = BenchSpeed(&bar);
  bar.Finish();
  if (!json_path.empty()) OrFail(kCommand, WriteJsonFile(json_path, out));
  std::cout << out.dump(2) << '\n';
}

}  // namespace

void RegisterBenchCalibrationCommand(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("calib", "Calibration engine against its floors and plain OpenCV (issue 4)");
  auto data = std::make_shared<std::string>();
  auto json_path = std::make_shared<std::string>();
  auto trials = std::make_shared<int>(30);
  auto scenes = std::make_shared<int>(5);
  const char* env = std::getenv("ANTHESIS_DATA_DIR");
  *data = env != nullptr ? env : "../shared/data";
  cmd->add_option("--data", *data, "Folder holding chessboard-stereo/ (real views)")->capture_default_str();
  cmd->add_option("--json", *json_path, "Also write the results here");
  cmd->add_option("--trials", *trials, "Synthetic trials per lens model and kind")->capture_default_str();
  cmd->add_option("--scenes", *scenes, "Rendered scenes of 20 views")->capture_default_str();
  cmd->callback([data, json_path, trials, scenes] { Run(*data, *json_path, *trials, *scenes); });
}

}  // namespace anthesis::cli
