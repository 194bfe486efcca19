// `anthesis calibrate --board 9x6 --square-mm S IMAGES... --out CAM.yaml [--model M]
//  [--right IMAGES...] [--json REPORT.json] [--png REPORT.png]`: calibrates one camera or a
// stereo pair from chessboard images, writes the camera file, a JSON report and a picture.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>

#include "calibration/calibration_job.h"
#include "calibration/camera_file.h"
#include "calibration/chessboard.h"
#include "calibration/report_image.h"
#include "calibration/view_quality.h"
#include "gui/cli/calibration_json.h"
#include "gui/cli/cli_common.h"
#include "gui/cli/commands.h"

namespace anthesis::cli {

namespace fs = std::filesystem;
namespace cal = anthesis::calibration;
using nlohmann::json;

namespace {

constexpr const char* kCommand = "calibrate";
constexpr int kExitInterrupted = 130;  // the shell's code for a job ended by Ctrl-C

// Set by SIGINT/SIGTERM. A signal handler can only reach a lock-free atomic with static storage,
// so this is the one file-level variable; CancelOnInterrupt owns its lifetime.
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void OnInterrupt(int) { g_interrupted.store(true); }

// While alive, Ctrl-C (or SIGTERM) asks the running calibration to stop: the engine notices
// between iterations, the command exits 130 and writes no partial files. A second Ctrl-C kills
// the process at once (SA_RESETHAND restores the default action).
class CancelOnInterrupt {
 public:
  CancelOnInterrupt() {
    g_interrupted.store(false);
    struct sigaction action {};
    action.sa_handler = OnInterrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~CancelOnInterrupt() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  CancelOnInterrupt(const CancelOnInterrupt&) = delete;
  CancelOnInterrupt& operator=(const CancelOnInterrupt&) = delete;

  const std::atomic<bool>* flag() const { return &g_interrupted; }
  // Ends the command (exit 130, one line on stderr) when an interrupt has arrived.
  void StopIfInterrupted(ProgressBar* bar) const {
    if (!g_interrupted.load()) return;
    bar->Finish();
    std::cerr << "anthesis " << kCommand << ": cancelled (interrupted); no files written" << std::endl;
    throw CLI::RuntimeError(kExitInterrupted);
  }

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

struct CalibrateArgs {
  std::string board;
  double square_mm = 0.0;
  std::vector<std::string> images;
  std::vector<std::string> right;
  std::string out;
  std::string model = "pinhole5";
  std::string format = "opencv";
  std::string json_path;
  std::string png_path;
  bool no_png = false;
  std::string loss = "huber";
  int folds = 5;
  double working_distance_mm = 300.0;
};

// One camera's images: detected, assessed, and the views kept (with what we learnt of each).
struct DetectedSet {
  std::vector<cal::BoardObservation> views;            // usable views
  std::vector<int> image_index;                        // views[i] came from images[image_index[i]]
  std::map<int, json> extras;                          // by view index
  json rejected = json::array();                       // images left out, with reasons
  std::vector<std::optional<cal::BoardObservation>> by_image;  // per image, for stereo pairing
  double detection_ms = 0.0;
};

DetectedSet Detect(const std::vector<std::string>& images, const cal::ChessboardSpec& board, const std::string& camera,
                   const CancelOnInterrupt& cancel, ProgressBar* bar, int done_before, int total, cv::Size* size) {
  DetectedSet set;
  cal::DetectionOptions detection;  // full resolution retry on: files are worth the time
  for (size_t i = 0; i < images.size(); ++i) {
    cancel.StopIfInterrupted(bar);
    bar->Update(static_cast<double>(done_before + i) / total, "detecting " + fs::path(images[i]).filename().string());
    const cv::Mat image = OrFail(kCommand, ReadImage(images[i], ImageRead::kGray));
    if (size->area() == 0) *size = image.size();
    if (image.size() != *size) {
      Fail(kCommand, MakeError(ErrorCode::kInvalidArgument,
                               "image '" + images[i] + "' is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                   " but the first image is " + std::to_string(size->width) + "x" + std::to_string(size->height)));
    }
    const cal::ChessboardDetection d = OrFail(kCommand, cal::DetectChessboard(image, board, detection));
    set.detection_ms += d.detection_ms;
    set.by_image.emplace_back();
    if (!d.found) {
      set.rejected.push_back({{"name", images[i]}, {"camera", camera}, {"stage", "detection"},
                              {"reason", "no complete " + std::to_string(board.cols) + "x" + std::to_string(board.rows) +
                                             " board found"}});
      continue;
    }
    const cal::ViewQuality q = OrFail(kCommand, cal::AssessView(d, board));
    if (!q.usable()) {
      json issues = json::array();
      for (const cal::ViewProblem& p : q.problems) issues.push_back(cal::ViewIssueName(p.issue));
      set.rejected.push_back({{"name", images[i]}, {"camera", camera}, {"stage", "quality"}, {"reason", q.Summary()}, {"issues", issues}});
      continue;
    }
    const int index = static_cast<int>(set.views.size());
    set.views.push_back(cal::BoardObservation::FromCorners(images[i], image.size(), d.corners, board));
    set.by_image.back() = set.views.back();
    set.image_index.push_back(static_cast<int>(i));
    set.extras[index] = {{"detector", cal::ChessboardDetectorName(d.detector)},
                         {"sharpness_px", std::isfinite(d.sharpness_px) ? json(d.sharpness_px) : json(nullptr)},
                         {"contrast", std::isfinite(q.contrast) ? json(q.contrast) : json(nullptr)},
                         {"tilt_deg", q.tilt_deg},
                         {"square_px", q.square_px},
                         {"detection_ms", d.detection_ms}};
  }
  return set;
}

// Views left out by the solver, in the same shape as the detection rejections.
void AddSolverRejections(const cal::MonoCalibration& c, const DetectedSet& set, const std::string& camera, json* rejected) {
  for (const cal::RejectedView& r : c.rejected_views) {
    rejected->push_back({{"name", set.views[static_cast<size_t>(r.input_index)].name}, {"camera", camera}, {"stage", "solve"}, {"reason", r.reason}});
  }
}

void PrintCamera(const std::string& name, const cal::CameraReport& r) {
  const cal::MonoCalibration& c = r.calibration;
  std::printf("%s: %s, %zu views, RMS %.3f px (all corners %.3f)", name.c_str(), cal::LensModelName(c.camera.lens),
              c.views.size(), c.rms_px, c.rms_all_px);
  if (r.cross_validation) std::printf(", held-out %.3f px", r.cross_validation->heldout_rms_px);
  std::printf("\n");
  for (const cal::ParameterEstimate& p : c.intrinsics) std::printf("  %-3s %14.6f +- %.6f\n", p.name.c_str(), p.value, p.std_dev);
  if (r.opencv) std::printf("  plain OpenCV on the same corners: RMS %.3f px, held-out %.3f px\n", r.opencv->rms_px, r.opencv->heldout_rms_px);
  if (r.uncertainty) {
    std::printf("  projection uncertainty at %.0f mm: centre %.3f px, mean %.3f px, worst %.3f px\n", r.uncertainty->working_distance,
                r.uncertainty->centre_px, r.uncertainty->mean_px, r.uncertainty->max_px);
  }
  for (const std::string& note : r.notes) std::printf("  note: %s\n", note.c_str());
}

void Run(const CalibrateArgs& args) {
  const cal::ChessboardSpec board = OrFail(kCommand, cal::ParseChessboardSpec(args.board, args.square_mm));
  cal::CalibrationJobOptions job;
  job.solve.lens = OrFail(kCommand, cal::ParseLensModel(args.model));
  job.solve.loss = OrFail(kCommand, cal::ParseRobustLoss(args.loss));
  job.folds = args.folds;
  job.working_distance = args.working_distance_mm;
  OrFail(kCommand, job.Validate());
  const cal::CalibrationFileFormat format = OrFail(kCommand, cal::ParseCalibrationFileFormat(args.format));
  const bool stereo = !args.right.empty();
  if (stereo && args.right.size() != args.images.size()) {
    Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, std::to_string(args.images.size()) + " left images but " +
                                                             std::to_string(args.right.size()) + " right images: give them in pairs"));
  }
  if (args.images.size() < 3) Fail(kCommand, MakeError(ErrorCode::kInvalidArgument, "need at least 3 images to calibrate"));
  const fs::path out(args.out);
  if (out.has_parent_path()) OrFail(kCommand, EnsureDirectory(out.parent_path()));

  ProgressBar bar(kCommand);
  const CancelOnInterrupt cancel;
  const int total_images = static_cast<int>(args.images.size() + args.right.size());
  cv::Size size;
  const DetectedSet left = Detect(args.images, board, stereo ? "left" : "camera", cancel, &bar, 0, total_images * 3, &size);
  DetectedSet right;
  if (stereo) right = Detect(args.right, board, "right", cancel, &bar, static_cast<int>(args.images.size()), total_images * 3, &size);

  const auto enough = [&](const DetectedSet& set, const char* which) {
    if (set.views.size() >= 3) return;
    std::string reasons;
    for (size_t i = 0; i < std::min<size_t>(2, set.rejected.size()); ++i) {
      reasons += (i ? "; " : " (") + fs::path(set.rejected[i]["name"].get<std::string>()).filename().string() + ": " +
                 set.rejected[i]["reason"].get<std::string>();
    }
    if (!reasons.empty()) reasons += set.rejected.size() > 2 ? "; ...)" : ")";
    Fail(kCommand, MakeError(ErrorCode::kFailedPrecondition,
                             "only " + std::to_string(set.views.size()) + " of " + std::to_string(set.by_image.size()) + " " +
                                 which + "images show a usable " + args.board + " board; calibration needs at least 3" + reasons));
  };
  enough(left, stereo ? "left " : "");
  if (stereo) enough(right, "right ");
  const Progress progress([&bar](double f, std::string_view stage) { bar.Update(1.0 / 3.0 + f * 2.0 / 3.0, std::string(stage)); },
                          cancel.flag());
  cal::CalibrationReport report;
  Expected<cal::CalibrationReport> solved = MakeError(ErrorCode::kInternal, "no calibration ran");
  if (stereo) {
    std::vector<cal::StereoPair> pairs;
    for (size_t i = 0; i < args.images.size(); ++i) {
      pairs.push_back({fs::path(args.images[i]).filename().string() + " / " + fs::path(args.right[i]).filename().string(),
                       left.by_image[i], right.by_image[i]});
    }
    solved = cal::RunStereoCalibration(pairs, job, progress);
  } else {
    solved = cal::RunMonoCalibration(left.views, job, progress);
  }
  cancel.StopIfInterrupted(&bar);  // also when the solve finished just as the signal came
  report = OrFail(kCommand, std::move(solved));
  bar.Finish();

  // The camera file.
  const cal::CalibrationFile file = cal::MakeCalibrationFile(report);
  std::vector<fs::path> written;
  if (format == cal::CalibrationFileFormat::kRos) {
    written = OrFail(kCommand, cal::SaveRosFiles(out, file));
  } else {
    OrFail(kCommand, cal::SaveOpenCvFile(out, file));
    written.push_back(out);
  }

  // The report: JSON and picture.
  json rejected = left.rejected;
  for (const json& r : right.rejected) rejected.push_back(r);
  AddSolverRejections(report.left.calibration, left, stereo ? "left" : "camera", &rejected);
  if (report.right) AddSolverRejections(report.right->calibration, right, "right", &rejected);
  json j = {{"command", "calibrate"},
            {"board", {{"cols", board.cols}, {"rows", board.rows}, {"square_mm", board.square_mm}}},
            {"model", cal::LensModelName(job.solve.lens)},
            {"stereo", stereo},
            {"images", args.images.size()},
            {"image_width", size.width},
            {"image_height", size.height}};
  const json left_json = CameraReportJson(report.left, left.extras);
  if (stereo) {
    const json right_json = CameraReportJson(*report.right, right.extras);
    j["rms_px"] = report.stereo->rms_px;
    const auto sq = [](const json& v) { return v.is_number() ? v.get<double>() * v.get<double>() : std::nan(""); };
    const double heldout = std::sqrt(0.5 * (sq(left_json["heldout_rms_px"]) + sq(right_json["heldout_rms_px"])));
    j["heldout_rms_px"] = std::isfinite(heldout) ? json(heldout) : json(nullptr);
    j["intrinsics"] = ParametersJson(report.stereo->left_intrinsics);
    j["right_intrinsics"] = ParametersJson(report.stereo->right_intrinsics);
    j["per_view"] = left_json["per_view"];
    j["left"] = left_json;
    j["right"] = right_json;
    j["stereo"] = StereoJson(*report.stereo);
  } else {
    j["rms_px"] = left_json["rms_px"];
    j["heldout_rms_px"] = left_json["heldout_rms_px"];
    j["intrinsics"] = left_json["intrinsics"];
    j["per_view"] = left_json["per_view"];
    j["camera"] = left_json;
  }
  j["rejected_views"] = rejected;
  j["timing_ms"] = {{"detection", left.detection_ms + right.detection_ms}, {"calibration", report.total_ms}};
  json files = json::array();
  for (const fs::path& p : written) files.push_back(p.string());
  j["camera_files"] = files;

  std::string png = args.png_path;
  if (png.empty() && !args.no_png && !args.json_path.empty()) png = fs::path(args.json_path).replace_extension(".png").string();
  if (!png.empty()) {
    const cv::Mat picture = OrFail(kCommand, cal::RenderReportImage(report, left.views, right.views,
                                                                    std::string("Anthesis calibration: ") + args.board + " board, " +
                                                                        cal::LensModelName(job.solve.lens)));
    OrFail(kCommand, WriteImage(png, picture));
    j["report_png"] = png;
  } else {
    j["report_png"] = nullptr;
  }
  if (!args.json_path.empty()) OrFail(kCommand, WriteJsonFile(args.json_path, j));

  // The summary a person reads.
  if (stereo) {
    PrintCamera("left", report.left);
    PrintCamera("right", *report.right);
    const cal::StereoCalibration& s = *report.stereo;
    std::printf("stereo: %d pairs, joint RMS %.3f px (OpenCV stereoCalibrate start %.3f), baseline %.4f +- %.4f mm\n", s.pairs_used,
                s.rms_px, s.opencv_rms_px, s.pose[6].value, s.pose[6].std_dev);
    std::printf("  rectified epipolar error: median %.3f px, 95%% %.3f px, max %.3f px over %d corners\n", s.epipolar.median_px,
                s.epipolar.p95_px, s.epipolar.max_px, s.epipolar.points);
    for (const cal::ParameterEstimate& p : s.pose) std::printf("  %-8s %12.6f +- %.6f\n", p.name.c_str(), p.value, p.std_dev);
    std::printf("  joint intrinsics (written to the file), left | right:\n");
    for (size_t i = 0; i < s.left_intrinsics.size(); ++i) {
      std::printf("  %-3s %14.6f +- %-10.6f | %14.6f +- %.6f\n", s.left_intrinsics[i].name.c_str(), s.left_intrinsics[i].value,
                  s.left_intrinsics[i].std_dev, s.right_intrinsics[i].value, s.right_intrinsics[i].std_dev);
    }
  } else {
    PrintCamera("camera", report.left);
  }
  if (!rejected.empty()) {
    std::printf("left out: %zu\n", rejected.size());
    for (const json& r : rejected) {
      std::printf("  %s: %s\n", r["name"].get<std::string>().c_str(), r["reason"].get<std::string>().c_str());
    }
  }
  for (const fs::path& p : written) std::printf("wrote %s\n", p.string().c_str());
  if (!args.json_path.empty()) std::printf("wrote %s\n", args.json_path.c_str());
  if (!png.empty()) std::printf("wrote %s\n", png.c_str());
}

}  // namespace

void RegisterCalibrateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate", "Calibrate a camera (or a stereo pair with --right) from chessboard images");
  auto args = std::make_shared<CalibrateArgs>();
  cmd->add_option("--board", args->board, "Inner corners COLSxROWS, e.g. 9x6")->required();
  cmd->add_option("--square-mm", args->square_mm, "Edge of one square in mm (1 = calibrate in square units)")->required();
  cmd->add_option("images", args->images, "Chessboard images (the left camera's for stereo)")->required();
  cmd->add_option("--right", args->right, "The right camera's images, paired in order with IMAGES (stereo)");
  cmd->add_option("--out", args->out, "Camera file to write (OpenCV YAML; ROS camera_info with --format ros)")->required();
  cmd->add_option("--model", args->model, "Lens model: pinhole5, pinhole8 (rational) or fisheye")->capture_default_str();
  cmd->add_option("--format", args->format, "Camera file format: opencv or ros")->capture_default_str();
  cmd->add_option("--json", args->json_path, "Write the full report as JSON (docs/json/calibrate.md)");
  cmd->add_option("--png", args->png_path, "Write the report picture here (default: beside --json)");
  cmd->add_flag("--no-png", args->no_png, "Do not write the report picture");
  cmd->add_option("--loss", args->loss, "Robust loss while outliers are found: huber, cauchy or none")->capture_default_str();
  cmd->add_option("--folds", args->folds, "Cross-validation folds (0 = skip)")->capture_default_str();
  cmd->add_option("--working-distance-mm", args->working_distance_mm, "Depth of the projection uncertainty map")
      ->capture_default_str();
  cmd->callback([args] { Run(*args); });
}

}  // namespace anthesis::cli
