// Stereo: census, disparity (ours and OpenCV's on the same pair), rectification and feature
// matching at the sizes the station uses (640x480, 64 disparities). Real time: the matchers
// use both cores.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <tuple>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"
#include "robot/sim/stereo_views.h"
#include "vision/census.h"
#include "vision/detector.h"
#include "vision/disparity.h"
#include "vision/flower_locator.h"
#include "vision/stereo_matching.h"
#include "vision/stereo_rectification.h"

namespace anthesis::vision {
namespace {

namespace sim = robot::sim;

// A leaf-like textured scene: background at disparity 12, a "flower" disc at 40.
struct Pair {
  cv::Mat left;
  cv::Mat right;
};

const Pair& TexturedPair() {
  static const Pair pair = [] {
    auto texture = [](uint64_t seed) {
      cv::Mat noise(960, 1280, CV_32F);
      cv::RNG rng(seed);
      rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
      cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3.0);
      cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
      cv::Mat t;
      cv::resize(noise, t, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
      return t;
    };
    const cv::Mat back = texture(1);
    const cv::Mat front = texture(2);
    auto shifted = [](const cv::Mat& t, double d) {
      cv::Mat out;
      const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, d, 0, 1, 0);
      cv::warpAffine(t, out, m, t.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
      return out;
    };
    cv::Mat left = back.clone();
    cv::Mat right = shifted(back, 12.0);
    cv::Mat disc(480, 640, CV_8UC1, cv::Scalar(0));
    cv::circle(disc, {320, 240}, 90, cv::Scalar(255), cv::FILLED);
    front.copyTo(left, disc);
    cv::Mat disc_right;
    cv::Mat move = (cv::Mat_<double>(2, 3) << 1, 0, -40, 0, 1, 0);
    cv::warpAffine(disc, disc_right, move, disc.size(), cv::INTER_NEAREST);
    shifted(front, 40.0).copyTo(right, disc_right);
    Pair p;
    left.convertTo(p.left, CV_8U);
    right.convertTo(p.right, CV_8U);
    return p;
  }();
  return pair;
}

void BM_StereoCensusTransform9x7(benchmark::State& state) {
  const Pair& p = TexturedPair();
  CensusOptions options;
  options.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(CensusTransform(p.left, options));
}
BENCHMARK(BM_StereoCensusTransform9x7)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void RunMatcher(benchmark::State& state, DisparityOptions options) {
  const Pair& p = TexturedPair();
  options.max_disparity = 63;
  options.threads = static_cast<int>(state.range(0));
  auto matcher = StereoMatcher::Create(options);
  if (!matcher.ok()) {
    state.SkipWithError(matcher.error().message.c_str());
    return;
  }
  (void)matcher->Compute(p.left, p.right);  // first call sizes the working memory
  for (auto _ : state) benchmark::DoNotOptimize(matcher->Compute(p.left, p.right));
}

void BM_StereoCensusWta640x480x64(benchmark::State& state) {
  DisparityOptions o;
  o.method = DisparityMethod::kCensus;
  RunMatcher(state, o);
}
BENCHMARK(BM_StereoCensusWta640x480x64)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoPaperCensus640x480x64(benchmark::State& state) { RunMatcher(state, DisparityOptions::PaperCensus(63)); }
BENCHMARK(BM_StereoPaperCensus640x480x64)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoSgm8Paths640x480x64(benchmark::State& state) { RunMatcher(state, DisparityOptions{}); }
BENCHMARK(BM_StereoSgm8Paths640x480x64)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoSgm4Paths640x480x64(benchmark::State& state) {
  DisparityOptions o;
  o.sgm_paths = 4;
  RunMatcher(state, o);
}
BENCHMARK(BM_StereoSgm4Paths640x480x64)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoSgmFlowerRois640x480(benchmark::State& state) {
  // Three flower ROIs of ~120x120 px: what locating needs instead of the whole frame.
  const Pair& p = TexturedPair();
  DisparityOptions o;
  o.max_disparity = 63;
  auto matcher = StereoMatcher::Create(o).value();
  const std::vector<cv::Rect> rois = {{260, 180, 120, 120}, {60, 60, 110, 110}, {450, 300, 120, 120}};
  (void)matcher.ComputeInRois(p.left, p.right, rois);
  for (auto _ : state) benchmark::DoNotOptimize(matcher.ComputeInRois(p.left, p.right, rois));
}
BENCHMARK(BM_StereoSgmFlowerRois640x480)->Unit(benchmark::kMillisecond)->UseRealTime();

// The Middlebury pairs of `anthesis bench stereo` (when $ANTHESIS_DATA_DIR/middlebury is there),
// with the bench's settings: ours in its "sgm" mode and StereoSGBM in the bench's default
// setting (arguments: pair, threads). Counters: the census and matching stages of our matcher,
// ms per pair.
struct MiddleburyPair {
  cv::Mat left;
  cv::Mat right;
  int num_disparities = 0;
};

const MiddleburyPair* Middlebury(int index) {
  static const std::vector<MiddleburyPair> pairs = [] {
    const char* root = std::getenv("ANTHESIS_DATA_DIR");
    const std::filesystem::path dir = std::filesystem::path(root != nullptr ? root : "../shared/data") / "middlebury";
    std::vector<MiddleburyPair> out;
    for (const auto& [scene, l, r, n] : {std::tuple{"tsukuba", "im3.png", "im4.png", 16},
                                         std::tuple{"venus", "im2.png", "im6.png", 32}}) {
      MiddleburyPair p;
      p.left = cv::imread((dir / scene / l).string(), cv::IMREAD_GRAYSCALE);
      p.right = cv::imread((dir / scene / r).string(), cv::IMREAD_GRAYSCALE);
      p.num_disparities = n;
      out.push_back(p);
    }
    return out;
  }();
  const MiddleburyPair& p = pairs[static_cast<size_t>(index)];
  return p.left.empty() || p.right.empty() ? nullptr : &p;
}

void BM_StereoSgmMiddlebury(benchmark::State& state) {
  const MiddleburyPair* p = Middlebury(static_cast<int>(state.range(0)));
  if (p == nullptr) {
    state.SkipWithError("no middlebury data (set ANTHESIS_DATA_DIR)");
    return;
  }
  DisparityOptions o;
  o.max_disparity = p->num_disparities - 1;
  o.fill_invalid = true;
  o.threads = static_cast<int>(state.range(1));
  auto matcher = StereoMatcher::Create(o).value();
  (void)matcher.Compute(p->left, p->right);
  double census = 0.0;
  double matching = 0.0;
  for (auto _ : state) {
    auto r = matcher.Compute(p->left, p->right);
    census += r->timings.census_ms;
    matching += r->timings.matching_ms;
  }
  state.counters["census_ms"] = benchmark::Counter(census, benchmark::Counter::kAvgIterations);
  state.counters["matching_ms"] = benchmark::Counter(matching, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_StereoSgmMiddlebury)->ArgsProduct({{0, 1}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();

// `anthesis bench stereo`'s speed pair: the first Middlebury pair (tsukuba) resized to 640x480
// in colour and then made grey, as the bench does; empty without the data.
const Pair& Tsukuba640x480() {
  static const Pair pair = [] {
    const char* root = std::getenv("ANTHESIS_DATA_DIR");
    const std::filesystem::path dir =
        std::filesystem::path(root != nullptr ? root : "../shared/data") / "middlebury" / "tsukuba";
    Pair p;
    for (const auto& [name, grey] : {std::pair{"im3.png", &p.left}, std::pair{"im4.png", &p.right}}) {
      const cv::Mat colour = cv::imread((dir / name).string());
      if (colour.empty()) return Pair{};
      cv::Mat resized;
      cv::resize(colour, resized, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
      cv::cvtColor(resized, *grey, cv::COLOR_BGR2GRAY);
    }
    return p;
  }();
  return pair;
}

// The census call of `bench stereo`'s 640x480x64 speed line (its options, its pair; arguments:
// threads, and 1 = between two timed calls the bench's "sgm" matcher runs untimed, as the other
// methods of the bench run between its census calls and leave the caches cold).
void BM_StereoCensusWtaTsukuba640x480x64(benchmark::State& state) {
  const Pair& p = Tsukuba640x480();
  if (p.left.empty()) {
    state.SkipWithError("no middlebury data (set ANTHESIS_DATA_DIR)");
    return;
  }
  DisparityOptions o;
  o.method = DisparityMethod::kCensus;
  o.max_disparity = 63;
  o.threads = static_cast<int>(state.range(0));
  auto matcher = StereoMatcher::Create(o).value();
  DisparityOptions between;
  between.max_disparity = 63;
  between.fill_invalid = true;
  auto other = StereoMatcher::Create(between).value();
  const bool cold = state.range(1) != 0;
  (void)matcher.Compute(p.left, p.right);
  (void)other.Compute(p.left, p.right);
  for (auto _ : state) {
    if (cold) {
      state.PauseTiming();
      benchmark::DoNotOptimize(other.Compute(p.left, p.right));
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(matcher.Compute(p.left, p.right));
  }
}
BENCHMARK(BM_StereoCensusWtaTsukuba640x480x64)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_StereoOpenCvSgbmMiddlebury(benchmark::State& state) {
  const MiddleburyPair* p = Middlebury(static_cast<int>(state.range(0)));
  if (p == nullptr) {
    state.SkipWithError("no middlebury data (set ANTHESIS_DATA_DIR)");
    return;
  }
  // bench stereo's default: block 1, P1 = 4, P2 = 16, prefilter cap 63, MODE_HH.
  auto sgbm = cv::StereoSGBM::create(0, p->num_disparities, 1, 4, 16, -1, 63, 0, 0, 0, cv::StereoSGBM::MODE_HH);
  cv::Mat d;
  sgbm->compute(p->left, p->right, d);
  for (auto _ : state) sgbm->compute(p->left, p->right, d);
}
BENCHMARK(BM_StereoOpenCvSgbmMiddlebury)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// OpenCV's matchers on the same pair, with the bench's default parameters.
void BM_StereoOpenCvBm640x480x64(benchmark::State& state) {
  const Pair& p = TexturedPair();
  auto bm = cv::StereoBM::create(64, 15);
  cv::Mat d;
  bm->compute(p.left, p.right, d);
  for (auto _ : state) bm->compute(p.left, p.right, d);
}
BENCHMARK(BM_StereoOpenCvBm640x480x64)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoOpenCvSgbm640x480x64(benchmark::State& state) {
  const Pair& p = TexturedPair();
  const int mode = static_cast<int>(state.range(0));
  auto sgbm = cv::StereoSGBM::create(0, 64, 5, 8 * 25, 32 * 25, 1, 63, 10, 100, 2, mode);
  cv::Mat d;
  sgbm->compute(p.left, p.right, d);
  for (auto _ : state) sgbm->compute(p.left, p.right, d);
}
BENCHMARK(BM_StereoOpenCvSgbm640x480x64)
    ->Arg(cv::StereoSGBM::MODE_SGBM)
    ->Arg(cv::StereoSGBM::MODE_SGBM_3WAY)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_StereoRectifyMotionPair(benchmark::State& state) {
  const Pair& p = TexturedPair();
  const calibration::CameraModel camera = calibration::CameraModel::PaperC();
  const auto rect = *RectifiedStereo::FromMotion(camera, Eigen::Vector3d(20.0, 3.0, 1.0));
  cv::Mat l, r;
  for (auto _ : state) benchmark::DoNotOptimize(rect.Rectify(p.left, p.right, l, r));
}
BENCHMARK(BM_StereoRectifyMotionPair)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoFeatureMatching(benchmark::State& state) {
  // A field of `n` stamen centroids on one 48.49 mm rig.
  const int n = static_cast<int>(state.range(0));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 640), v(0, 480), d(50, 190);
  std::vector<StereoFeature> left, right;
  for (int i = 0; i < n; ++i) {
    const double x = u(rng), y = v(rng), disparity = d(rng);
    left.push_back({{x, y}, 0.0});
    right.push_back({{x - disparity, y + 0.3}, 0.0});
  }
  FeatureMatchOptions options;
  options.min_disparity_px = 40;
  options.max_disparity_px = 200;
  for (auto _ : state) benchmark::DoNotOptimize(MatchStereoFeatures(left, right, options));
}
BENCHMARK(BM_StereoFeatureMatching)->Arg(10)->Arg(40)->Unit(benchmark::kMicrosecond);

// Locating the flowers of rendered 640x480 pairs as `anthesis bench locate` sets them up
// (seeds 1.., noise and blur on, the working range 0.7..1.3 x the scenes' depths): cantaloupe
// from two views of the camera moved 30 mm (paper C), chrysanthemum from the 48.49 mm
// binocular head (paper H). Arg 0: the stereo stage on the detections made beforehand; 1: with
// the 2D detection. One iteration locates one pair; the pairs are cycled.
struct LocateSet {
  std::vector<sim::ViewPair> pairs;
  std::vector<DetectionResult> first;
  std::vector<DetectionResult> second;
  std::optional<Expected<FlowerLocator>> locator;  // Create() once per species
};

LocateSet& RenderedLocateSet(Species species) {
  static std::map<Species, LocateSet> sets;
  LocateSet& set = sets[species];
  if (set.locator) return set;
  const bool binocular = species == Species::kChrysanthemum;
  const calibration::CameraModel camera = binocular ? calibration::CameraModel::Ideal(640, 480, 640.0, 319.5, 239.5)
                                                    : calibration::CameraModel::PaperC();
  sim::SceneOptions scene = sim::SceneOptions::ForSpecies(species);
  scene.camera = camera;
  const auto renderer = *sim::SceneRenderer::Create(camera, sim::RenderOptions{});
  const Eigen::Vector3d motion(30.0, 0.0, 0.0);
  const double baseline = 48.49;
  const auto stereo = binocular ? *RectifiedStereo::Create(camera, camera,
                                                           Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-baseline, 0, 0)))
                                : *RectifiedStereo::FromMotion(camera, motion);
  LocatorOptions lo;
  lo.detector.species = species;
  lo.min_depth_mm = 0.7 * scene.depth_min_mm;
  lo.max_depth_mm = 1.3 * scene.depth_max_mm;
  set.locator.emplace(FlowerLocator::Create(stereo, lo));
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const auto world = *sim::GenerateWorld(scene, seed);
    const Rigid3 pose = world.framing_camera_from_world;
    set.pairs.push_back(binocular ? *sim::RenderBinocularPair(renderer, world, pose, baseline)
                                  : *sim::RenderGantryPair(renderer, world, pose, pose.rotation.inverse() * motion));
    const sim::ViewPair& p = set.pairs.back();
    set.first.push_back(*DetectFlowers(p.first.image, (**set.locator).left_detector()));
    set.second.push_back(binocular ? *DetectFlowers(p.second.image, (**set.locator).right_detector()) : DetectionResult{});
  }
  return set;
}

void RunLocate(benchmark::State& state, Species species) {
  LocateSet& set = RenderedLocateSet(species);
  FlowerLocator& locator = **set.locator;
  const bool binocular = species == Species::kChrysanthemum;
  const bool with_detection = state.range(0) == 1;
  size_t k = 0;
  for (auto _ : state) {
    const sim::ViewPair& p = set.pairs[k];
    if (binocular) {
      benchmark::DoNotOptimize(with_detection ? locator.LocateBinocular(p.first.image, p.second.image)
                                              : locator.LocateBinocular(p.first.image, p.second.image, set.first[k],
                                                                        set.second[k]));
    } else {
      benchmark::DoNotOptimize(with_detection ? locator.LocateTwoView(p.first.image, p.second.image)
                                              : locator.LocateTwoView(p.first.image, p.second.image, set.first[k]));
    }
    k = (k + 1) % set.pairs.size();
  }
}

void BM_StereoLocateCantaloupeTwoView(benchmark::State& state) { RunLocate(state, Species::kCantaloupe); }
BENCHMARK(BM_StereoLocateCantaloupeTwoView)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StereoLocateChrysanthemumBinocular(benchmark::State& state) { RunLocate(state, Species::kChrysanthemum); }
BENCHMARK(BM_StereoLocateChrysanthemumBinocular)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace anthesis::vision
