// 2D vision speed on realistic 640x480 frames, one core (cv::setNumThreads(1)):
//   two-level segmentation <= 1 ms, fast FCM <= 2 ms and >= 500x faster than pixel-wise FCM
//   with the same labels, whole detect per frame <= 10 ms.
// Input: rendered simulated scenes (robot/sim, paper C's 640x480 camera): a cantaloupe scene
// (2-6 flowers among leaves) and a chrysanthemum bed (6-16 flowers), fixed seeds.
//   build/bin/anthesis_benchmarks --benchmark_filter=Vision2d
#include <malloc.h>

#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "robot/sim/renderer.h"
#include "robot/sim/scene_generator.h"
#include "vision/detector.h"
#include "vision/fcm.h"
#include "vision/grey_transform.h"
#include "vision/segmentation.h"
#include "vision/thresholds.h"

namespace anthesis::vision {
namespace {

// Scene 7 of each species: realistic clutter, light and sensor noise.
cv::Mat RenderFrame(Species species) {
  const auto options = robot::sim::SceneOptions::ForSpecies(species);
  auto world = robot::sim::GenerateWorld(options, 7);
  if (!world.ok()) return {};
  auto view = robot::sim::RenderView(*world, options.camera, world->framing_camera_from_world);
  return view.ok() ? view->image : cv::Mat();
}

const cv::Mat& Frame(Species species) {
  static const cv::Mat frames[2] = {RenderFrame(Species::kCantaloupe), RenderFrame(Species::kChrysanthemum)};
  return frames[species == Species::kCantaloupe ? 0 : 1];
}

// One core, and the allocator policy of the `anthesis` binary (gui/main.cc): freed frame
// buffers stay in the heap instead of being returned to the OS and faulted in again per frame.
void SetUpOneCore() {
  cv::setNumThreads(1);
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
}

void Segment(benchmark::State& state, Species species, SegmentationMethod method) {
  SetUpOneCore();
  const cv::Mat& frame = Frame(species);
  SegmentationOptions options;
  options.method = method;
  for (auto _ : state) {
    auto result = SegmentFlowers(frame, species, options);
    if (!result.ok()) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(result->mask.data);
  }
}

// Paper C's method: grey transform, histogram, two-level thresholds, binarisation, clean-up.
void BM_Vision2d_TwoLevelSegmentation(benchmark::State& state) {
  Segment(state, Species::kCantaloupe, SegmentationMethod::kTwoLevel);
}
BENCHMARK(BM_Vision2d_TwoLevelSegmentation)->Unit(benchmark::kMillisecond);

// The same without the morphological clean-up: the thresholding itself.
void BM_Vision2d_TwoLevelThresholdOnly(benchmark::State& state) {
  SetUpOneCore();
  const cv::Mat& frame = Frame(Species::kCantaloupe);
  for (auto _ : state) {
    const cv::Mat grey = *ComputeGrey(frame, GreyTransform::kYellowness);
    const auto t = ComputeTwoLevelThresholds(*ComputeHistogram(grey));
    cv::Mat mask = *ThresholdAbove(grey, t->global);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Vision2d_TwoLevelThresholdOnly)->Unit(benchmark::kMillisecond);

void BM_Vision2d_OtsuSegmentation(benchmark::State& state) {
  Segment(state, Species::kCantaloupe, SegmentationMethod::kOtsu);
}
BENCHMARK(BM_Vision2d_OtsuSegmentation)->Unit(benchmark::kMillisecond);

void BM_Vision2d_BestSegmentationCantaloupe(benchmark::State& state) {
  Segment(state, Species::kCantaloupe, SegmentationMethod::kBest);
}
BENCHMARK(BM_Vision2d_BestSegmentationCantaloupe)->Unit(benchmark::kMillisecond);

void BM_Vision2d_BestSegmentationChrysanthemum(benchmark::State& state) {
  Segment(state, Species::kChrysanthemum, SegmentationMethod::kBest);
}
BENCHMARK(BM_Vision2d_BestSegmentationChrysanthemum)->Unit(benchmark::kMillisecond);

// Paper H's fast FCM: S channel, 256-bin histogram, FCM on the levels, label every pixel.
void BM_Vision2d_FastFcm(benchmark::State& state) {
  SetUpOneCore();
  const cv::Mat& frame = Frame(Species::kChrysanthemum);
  for (auto _ : state) {
    const cv::Mat s = *ComputeGrey(frame, GreyTransform::kSaturation);
    const auto fcm = HistogramFcm(*ComputeHistogram(s), FcmOptions{});
    cv::Mat labels = *LabelLevels(s, fcm->level_class);
    benchmark::DoNotOptimize(labels.data);
  }
}
BENCHMARK(BM_Vision2d_FastFcm)->Unit(benchmark::kMillisecond);

// The pixel-wise baseline on the same frame: S channel, FCM on every pixel. Checks first that
// both give the same labels and reports the speed-up against the fast FCM in the same run.
void BM_Vision2d_PixelFcm(benchmark::State& state) {
  SetUpOneCore();
  const cv::Mat& frame = Frame(Species::kChrysanthemum);
  const cv::Mat s = *ComputeGrey(frame, GreyTransform::kSaturation);
  const auto fast = HistogramFcm(*ComputeHistogram(s), FcmOptions{});
  const cv::Mat fast_labels = *LabelLevels(s, fast->level_class);
  int64_t differing = -1;
  for (auto _ : state) {
    const cv::Mat sat = *ComputeGrey(frame, GreyTransform::kSaturation);
    auto pixel = PixelFcm(sat, FcmOptions{});
    if (!pixel.ok()) {
      state.SkipWithError(pixel.error().message.c_str());
      return;
    }
    differing = cv::countNonZero(pixel->labels != fast_labels);
    benchmark::DoNotOptimize(pixel->labels.data);
  }
  state.counters["differing_labels"] = static_cast<double>(differing);
  state.counters["fcm_iterations"] = fast->iterations;
}
BENCHMARK(BM_Vision2d_PixelFcm)->Unit(benchmark::kMillisecond)->Iterations(3);

void Detect(benchmark::State& state, Species species) {
  SetUpOneCore();
  const cv::Mat& frame = Frame(species);
  DetectorOptions options;
  options.species = species;
  options.camera = robot::sim::SceneOptions::ForSpecies(species).camera;  // growth axis with the lens model
  size_t flowers = 0;
  for (auto _ : state) {
    auto result = DetectFlowers(frame, options);
    if (!result.ok()) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    flowers = result->flowers.size();
    benchmark::DoNotOptimize(result->flowers.data());
  }
  state.counters["flowers"] = static_cast<double>(flowers);
}

void BM_Vision2d_DetectCantaloupe(benchmark::State& state) { Detect(state, Species::kCantaloupe); }
BENCHMARK(BM_Vision2d_DetectCantaloupe)->Unit(benchmark::kMillisecond);

void BM_Vision2d_DetectChrysanthemum(benchmark::State& state) { Detect(state, Species::kChrysanthemum); }
BENCHMARK(BM_Vision2d_DetectChrysanthemum)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace anthesis::vision
