#include "vision/mask_cleanup.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vision/flower_regions.h"
#include "vision/segmentation_metrics.h"

namespace anthesis::vision {
namespace {

TEST(CleanMask, RemovesSpecksAndFillsEnclosedHoles) {
  cv::Mat mask = cv::Mat::zeros(60, 60, CV_8UC1);
  cv::circle(mask, {30, 30}, 15, cv::Scalar(255), cv::FILLED);
  cv::circle(mask, {30, 30}, 4, cv::Scalar(0), cv::FILLED);  // the darker pistil
  mask.at<uint8_t>(5, 5) = 255;                               // a speck
  const auto clean = CleanMask(mask, MaskCleanupOptions{});
  ASSERT_TRUE(clean.ok());
  EXPECT_EQ(clean->at<uint8_t>(30, 30), 255);
  EXPECT_EQ(clean->at<uint8_t>(5, 5), 0);
  EXPECT_EQ(clean->at<uint8_t>(30, 46), 0);
}

TEST(CleanMask, DropsSmallComponentsAndKeepsLargeHolesOpen) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::rectangle(mask, cv::Rect(2, 2, 6, 6), cv::Scalar(255), cv::FILLED);  // 36 px
  cv::rectangle(mask, cv::Rect(20, 20, 70, 70), cv::Scalar(255), cv::FILLED);
  cv::rectangle(mask, cv::Rect(25, 25, 60, 60), cv::Scalar(0), cv::FILLED);  // 3600 px hole
  MaskCleanupOptions options;
  options.min_area_px = 50;
  options.max_hole_fraction = 0.2;  // 2000 px
  const auto clean = CleanMask(mask, options);
  ASSERT_TRUE(clean.ok());
  EXPECT_EQ(clean->at<uint8_t>(4, 4), 0);
  EXPECT_EQ(clean->at<uint8_t>(50, 50), 0);
  EXPECT_EQ(clean->at<uint8_t>(22, 50), 255);
  options.max_hole_fraction = std::nan("");
  EXPECT_FALSE(CleanMask(mask, options).ok());
  EXPECT_FALSE(CleanMask(cv::Mat(), MaskCleanupOptions{}).ok());
}

TEST(FillNearlyEnclosedHoles, FillsADiscInsideAnOpenRing) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::circle(mask, {50, 50}, 30, cv::Scalar(255), cv::FILLED);
  cv::circle(mask, {50, 50}, 15, cv::Scalar(0), cv::FILLED);
  cv::rectangle(mask, cv::Rect(48, 10, 4, 30), cv::Scalar(0), cv::FILLED);  // a 4 px gap to the outside
  cv::Mat filled = mask.clone();
  FillHoles(filled, 1e9);
  EXPECT_EQ(filled.at<uint8_t>(50, 50), 0);  // not enclosed: plain hole filling leaves it
  FillNearlyEnclosedHoles(mask, 6);
  EXPECT_EQ(mask.at<uint8_t>(50, 50), 255);
  EXPECT_EQ(mask.at<uint8_t>(5, 5), 0);
  EXPECT_EQ(mask.at<uint8_t>(50, 85), 0);
}

// The definition FillHoles had before it worked on runs: flood the background from a
// one-pixel frame (4-connected); what stays unflooded is a hole; holes filled all at once when
// together within the limit, else each 8-connected hole within it.
cv::Mat FillHolesByFlood(const cv::Mat& mask, double max_hole_px) {
  cv::Mat out = mask.clone();
  cv::Mat padded;
  cv::copyMakeBorder(out, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128), nullptr, cv::Scalar(), cv::Scalar(), 4);
  const cv::Mat holes = padded(cv::Rect(1, 1, out.cols, out.rows)) == 0;
  if (cv::countNonZero(holes) <= max_hole_px) {
    out.setTo(255, holes);
    return out;
  }
  cv::Mat labels;
  cv::Mat stats;
  cv::Mat centroids;
  cv::connectedComponentsWithStats(holes, labels, stats, centroids, 8, CV_32S);
  for (int y = 0; y < out.rows; ++y) {
    for (int x = 0; x < out.cols; ++x) {
      const int l = labels.at<int>(y, x);
      if (l > 0 && stats.at<int>(l, cv::CC_STAT_AREA) <= max_hole_px) out.at<uint8_t>(y, x) = 255;
    }
  }
  return out;
}

TEST(FillHoles, FillsExactlyWhatAFloodOfTheBackgroundFromTheBorderLeaves) {
  // Random speckle at several densities (holes of every shape, diagonal gaps that a
  // 4-connected flood does not pass, runs at the border), rings, limits that fill all, some
  // or none of the holes, odd widths and a sub-matrix view.
  cv::RNG rng(11);
  int compared = 0;
  int with_holes = 0;
  for (int trial = 0; trial < 60; ++trial) {
    cv::Mat noise(23 + trial, 37 + 3 * trial, CV_8UC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 100);
    cv::Mat mask = noise < 30 + trial % 40;
    mask.setTo(255 - (trial % 3) * 50, mask);  // non-zero need not be 255
    if (trial % 4 == 0) cv::circle(mask, {mask.cols / 2, mask.rows / 2}, mask.rows / 3, cv::Scalar(255), 2);
    for (const double limit : {1e9, 3.0, 0.0, 20.0}) {
      const cv::Mat expected = FillHolesByFlood(mask, limit);
      cv::Mat got = mask.clone();
      FillHoles(got, limit);
      ASSERT_EQ(cv::countNonZero(got != expected), 0) << "trial " << trial << " limit " << limit;
      ++compared;
      if (limit == 1e9 && cv::countNonZero(expected != mask) > 0) ++with_holes;
    }
  }
  EXPECT_GT(with_holes, 30);  // the masks do have holes to fill
  // A view into a larger image: only the view is filled, its own border is the border.
  cv::Mat big = cv::Mat::zeros(50, 50, CV_8UC1);
  cv::rectangle(big, cv::Rect(10, 10, 30, 30), cv::Scalar(255), 2);
  cv::Mat view = big(cv::Rect(5, 5, 30, 40));
  const cv::Mat expected = FillHolesByFlood(view, 1e9);
  FillHoles(view, 1e9);
  EXPECT_EQ(cv::countNonZero(view != expected), 0);
  EXPECT_EQ(big.at<uint8_t>(20, 20), 0);  // the square is cut by the view's edge: not enclosed
  EXPECT_EQ(compared, 240);
}

TEST(AddTouchingComponents, AddsOnlyComponentsThatTouch) {
  cv::Mat primary = cv::Mat::zeros(40, 40, CV_8UC1);
  cv::rectangle(primary, cv::Rect(5, 5, 10, 10), cv::Scalar(255), cv::FILLED);
  cv::Mat secondary = cv::Mat::zeros(40, 40, CV_8UC1);
  cv::rectangle(secondary, cv::Rect(15, 5, 5, 5), cv::Scalar(255), cv::FILLED);   // touches
  cv::rectangle(secondary, cv::Rect(30, 30, 5, 5), cv::Scalar(255), cv::FILLED);  // does not
  const cv::Mat out = AddTouchingComponents(primary, secondary);
  EXPECT_EQ(out.at<uint8_t>(7, 17), 255);
  EXPECT_EQ(out.at<uint8_t>(32, 32), 0);
  EXPECT_EQ(cv::countNonZero(out), 100 + 25);
}

// The definition KeepComponentsContaining must meet: label the mask's 8-connected components and
// keep (as 255) those with a marker pixel.
cv::Mat ComponentsWithAMarkerByDefinition(const cv::Mat& mask, const cv::Mat& marker) {
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<uint8_t> keep(n, 0);
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      if (marker.at<uint8_t>(y, x) != 0) keep[labels.at<int>(y, x)] = 1;
    }
  }
  keep[0] = 0;
  cv::Mat expected = cv::Mat::zeros(mask.size(), CV_8UC1);
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) expected.at<uint8_t>(y, x) = keep[labels.at<int>(y, x)] != 0 ? 255 : 0;
  }
  return expected;
}

// Sparse markers and masks of any non-zero value (1 and 2 do not share a bit): the runs skipped
// eight pixels at a time must still find every pixel set in both.
TEST(KeepComponentsContaining, FindsSparseMarkersWhateverTheMaskValues) {
  cv::RNG rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat noise(40 + trial, 67 + trial, CV_8UC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 100);
    cv::Mat mask = cv::Mat::zeros(noise.size(), CV_8UC1);
    mask.setTo(1 + trial % 2, noise < 40);
    cv::Mat marker_noise(mask.size(), CV_8UC1);
    rng.fill(marker_noise, cv::RNG::UNIFORM, 0, 1000);
    cv::Mat marker = cv::Mat::zeros(mask.size(), CV_8UC1);
    marker.setTo(2, marker_noise < 4);
    const cv::Mat expected = ComponentsWithAMarkerByDefinition(mask, marker);
    const cv::Mat out = KeepComponentsContaining(mask, marker);
    EXPECT_EQ(cv::countNonZero(out != expected), 0) << "trial " << trial;
    EXPECT_GT(cv::countNonZero(expected), 0) << "trial " << trial;
  }
}

TEST(KeepComponentsContaining, KeepsExactlyTheEightConnectedComponentsWithAMarkerPixel) {
  // Random speckle (many components, diagonal joins, the image border) against the
  // definition: label the 8-connected components and keep those with a marker pixel.
  cv::RNG rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat noise(47 + trial, 61, CV_8UC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 100);
    const cv::Mat mask = noise < 45 + trial % 5;
    cv::Mat marker(mask.size(), CV_8UC1);
    rng.fill(marker, cv::RNG::UNIFORM, 0, 100);
    marker = marker < 3;
    const cv::Mat expected = ComponentsWithAMarkerByDefinition(mask, marker);
    const cv::Mat out = KeepComponentsContaining(mask, marker);
    ASSERT_EQ(out.type(), CV_8UC1);
    EXPECT_EQ(cv::countNonZero(out != expected), 0) << "trial " << trial;
    EXPECT_GT(cv::countNonZero(out), 0) << "trial " << trial;
    EXPECT_LT(cv::countNonZero(out), cv::countNonZero(mask)) << "trial " << trial;
  }
  // A sub-matrix view (not continuous) works the same.
  cv::Mat big = cv::Mat::zeros(30, 40, CV_8UC1);
  cv::rectangle(big, cv::Rect(12, 12, 6, 6), cv::Scalar(255), cv::FILLED);
  cv::rectangle(big, cv::Rect(25, 12, 4, 4), cv::Scalar(255), cv::FILLED);
  cv::Mat mark = cv::Mat::zeros(30, 40, CV_8UC1);
  mark.at<uint8_t>(14, 14) = 255;
  const cv::Rect roi(10, 10, 20, 15);
  const cv::Mat kept = KeepComponentsContaining(big(roi), mark(roi));
  EXPECT_EQ(cv::countNonZero(kept), 36);
  EXPECT_EQ(kept.at<uint8_t>(4, 4), 255);
  EXPECT_EQ(kept.at<uint8_t>(3, 16), 0);
}

TEST(FlowerRegions, FiltersByAreaAndGivesContours) {
  cv::Mat mask = cv::Mat::zeros(80, 120, CV_8UC1);
  cv::circle(mask, {30, 40}, 20, cv::Scalar(255), cv::FILLED);
  cv::rectangle(mask, cv::Rect(100, 5, 5, 5), cv::Scalar(255), cv::FILLED);  // 25 px: dropped
  cv::rectangle(mask, cv::Rect(90, 50, 30, 30), cv::Scalar(255), cv::FILLED);  // on the border
  const auto set = ExtractFlowerRegions(mask, RegionOptions{});
  ASSERT_TRUE(set.ok());
  ASSERT_EQ(set->regions.size(), 2u);
  EXPECT_NEAR(set->regions[0].centroid.x, 30.0, 0.1);
  EXPECT_NEAR(set->regions[0].centroid.y, 40.0, 0.1);
  EXPECT_FALSE(set->regions[0].touches_border);
  EXPECT_TRUE(set->regions[1].touches_border);
  EXPECT_GT(set->regions[0].contour.size(), 100u);
  EXPECT_EQ(set->regions[1].area_px, 900);
  RegionOptions drop;
  drop.drop_border_touching = true;
  EXPECT_EQ(ExtractFlowerRegions(mask, drop)->regions.size(), 1u);
  drop.min_area_px = 0;
  EXPECT_FALSE(ExtractFlowerRegions(mask, drop).ok());
}

TEST(FindDistancePeaks, GivesOnePeakPerDiscJoinedByANeck) {
  cv::Mat mask = cv::Mat::zeros(100, 160, CV_8UC1);
  cv::circle(mask, {45, 50}, 28, cv::Scalar(255), cv::FILLED);
  cv::circle(mask, {112, 52}, 22, cv::Scalar(255), cv::FILLED);
  cv::rectangle(mask, cv::Rect(60, 45, 40, 9), cv::Scalar(255), cv::FILLED);  // neck, 9 px wide
  const auto peaks = FindDistancePeaks(mask);
  ASSERT_EQ(peaks.size(), 2u);
  EXPECT_NEAR(peaks[0].x, 45.0, 1.5);  // the deeper disc first
  EXPECT_NEAR(peaks[0].y, 50.0, 1.5);
  EXPECT_NEAR(peaks[1].x, 112.0, 1.5);
  EXPECT_NEAR(peaks[1].y, 52.0, 1.5);
  // Overlapping so much that the saddle is barely below the smaller disc: one flower shape.
  cv::Mat fused = cv::Mat::zeros(100, 160, CV_8UC1);
  cv::circle(fused, {60, 50}, 28, cv::Scalar(255), cv::FILLED);
  cv::circle(fused, {85, 50}, 26, cv::Scalar(255), cv::FILLED);
  EXPECT_EQ(FindDistancePeaks(fused).size(), 1u);
}

// FindDistancePeaks by its definition, written plainly: the mask's pixels by descending
// distance (ties by index), merged in that order with their processed 8-neighbours; where two
// components meet, the one with the lower maximum is a peak when it qualifies.
std::vector<cv::Point2d> DistancePeaksByDefinition(const cv::Mat& mask, const DistancePeakOptions& o) {
  cv::Mat dist;
  cv::distanceTransform(mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const int cols = dist.cols;
  const float* d = dist.ptr<float>(0);
  std::vector<int> order;
  for (int i = 0; i < static_cast<int>(dist.total()); ++i) {
    if (d[i] > 0.f) order.push_back(i);
  }
  std::vector<cv::Point2d> peaks;
  if (order.empty()) return peaks;
  std::stable_sort(order.begin(), order.end(), [d](int a, int b) { return d[a] > d[b]; });
  std::vector<int> parent(dist.total(), -1);
  std::vector<int> peak_of(dist.total(), -1);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i];
    return i;
  };
  const double top = d[order.front()];
  std::vector<int> significant;
  for (const int p : order) {
    parent[p] = p;
    peak_of[p] = p;
    for (int k = 0; k < 8; ++k) {
      const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
      const int dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
      const int nx = p % cols + dx[k];
      const int ny = p / cols + dy[k];
      if (nx < 0 || ny < 0 || nx >= cols || ny >= dist.rows || parent[ny * cols + nx] < 0) continue;
      const int a = find(p);
      const int b = find(ny * cols + nx);
      if (a == b) continue;
      const int high = d[peak_of[a]] >= d[peak_of[b]] ? a : b;
      const int low = high == a ? b : a;
      const double h = d[peak_of[low]];
      if (h >= o.min_peak_px && h >= o.min_peak_ratio * top && h - d[p] >= std::max(o.min_rise_px, o.min_rise_fraction * h)) {
        significant.push_back(peak_of[low]);
      }
      parent[low] = high;
    }
  }
  if (top >= o.min_peak_px) significant.push_back(peak_of[find(order.front())]);
  std::stable_sort(significant.begin(), significant.end(), [d](int a, int b) { return d[a] > d[b]; });
  for (const int s : significant) peaks.emplace_back(s % cols, s / cols);
  return peaks;
}

TEST(FindDistancePeaks, EqualsItsDefinitionOnRandomBlobs) {
  // Overlapping discs and speckle (many saddles, equal distances, the mask border), default
  // and loose options (many peaks).
  cv::RNG rng(17);
  DistancePeakOptions loose;
  loose.min_peak_px = 1.0;
  loose.min_peak_ratio = 0.0;
  loose.min_rise_px = 0.0;
  loose.min_rise_fraction = 0.0;
  size_t peaks_seen = 0;
  for (int trial = 0; trial < 30; ++trial) {
    cv::Mat mask = cv::Mat::zeros(60 + trial, 90, CV_8UC1);
    for (int k = 0; k < 3 + trial % 6; ++k) {
      cv::circle(mask, {rng.uniform(0, mask.cols), rng.uniform(0, mask.rows)}, rng.uniform(3, 25), cv::Scalar(255), cv::FILLED);
    }
    cv::Mat noise(mask.size(), CV_8UC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 100);
    mask.setTo(0, noise < 3);
    for (const DistancePeakOptions& o : {DistancePeakOptions{}, loose}) {
      const auto expected = DistancePeaksByDefinition(mask, o);
      const auto got = FindDistancePeaks(mask, o);
      ASSERT_EQ(got.size(), expected.size()) << "trial " << trial;
      for (size_t i = 0; i < got.size(); ++i) {
        ASSERT_EQ(got[i], expected[i]) << "trial " << trial << " peak " << i;
      }
      peaks_seen += got.size();
    }
  }
  EXPECT_GT(peaks_seen, 200u);
}

// A small flower overlapping a large one (white on white, no neck), each seed sized by its
// stamen disc: the sized flood gives the small flower its own disc; the distance watershed,
// flooding from the large disc's deep interior, takes most of it into the large flower.
TEST(SplitBySizedSeeds, GivesASmallOverlappingFlowerItsOwnDisc) {
  cv::Mat mask = cv::Mat::zeros(120, 180, CV_8UC1);
  cv::circle(mask, {60, 60}, 45, cv::Scalar(255), cv::FILLED);
  cv::circle(mask, {118, 66}, 20, cv::Scalar(255), cv::FILLED);  // overlaps the large one by 7 px
  cv::Mat small_disc = cv::Mat::zeros(mask.size(), CV_8UC1);
  cv::circle(small_disc, {118, 66}, 20, cv::Scalar(255), cv::FILLED);
  cv::Mat large_disc = cv::Mat::zeros(mask.size(), CV_8UC1);
  cv::circle(large_disc, {60, 60}, 45, cv::Scalar(255), cv::FILLED);
  const std::vector<cv::Point2d> seeds = {{60, 60}, {118, 66}};
  const auto sized = SplitBySizedSeeds(mask, seeds, {11.0, 5.0});
  ASSERT_EQ(sized.size(), 2u);
  // Every region pixel goes to exactly one part.
  EXPECT_EQ(cv::countNonZero(sized[0]) + cv::countNonZero(sized[1]), cv::countNonZero(mask));
  EXPECT_EQ(cv::countNonZero(sized[0] & sized[1]), 0);
  const auto share = [](const cv::Mat& part, const cv::Mat& disc) {
    return static_cast<double>(cv::countNonZero(part & disc)) / cv::countNonZero(disc);
  };
  EXPECT_GT(share(sized[1], small_disc), 0.85);
  EXPECT_GT(share(sized[0], large_disc), 0.97);
  const auto watershed = SplitBySeeds(mask, seeds);
  EXPECT_LT(share(watershed[1], small_disc), share(sized[1], small_disc));
  // Equal radii: the geodesic Voronoi, the cut halfway between the seeds along their line.
  const auto equal = SplitBySizedSeeds(mask, seeds, {1.0, 1.0});
  EXPECT_EQ(equal[1].at<uint8_t>(66, 95), 255);
  EXPECT_EQ(equal[0].at<uint8_t>(62, 85), 255);
  // A seed outside the region or without a radius gets an empty part; the other takes all.
  const auto outside = SplitBySizedSeeds(mask, {{60, 60}, {2, 2}, {118, 66}}, {11.0, 4.0, 0.0});
  ASSERT_EQ(outside.size(), 3u);
  EXPECT_EQ(cv::countNonZero(outside[1]), 0);
  EXPECT_EQ(cv::countNonZero(outside[2]), 0);
  EXPECT_EQ(cv::countNonZero(outside[0]), cv::countNonZero(mask));
  EXPECT_TRUE(SplitBySizedSeeds(mask, {}, {}).empty());
}

TEST(FindDistancePeaks, IgnoresPetalLobesSmallBlobsAndEmptyMasks) {
  // A five-petal flower: the lobes bulge but rise no saddle above the centre.
  cv::Mat flower = cv::Mat::zeros(120, 120, CV_8UC1);
  cv::circle(flower, {60, 60}, 22, cv::Scalar(255), cv::FILLED);
  for (int k = 0; k < 5; ++k) {
    const double th = 2.0 * 3.14159265358979 * k / 5.0;
    cv::circle(flower, {60 + static_cast<int>(28 * std::cos(th)), 60 + static_cast<int>(28 * std::sin(th))}, 16,
               cv::Scalar(255), cv::FILLED);
  }
  const auto peaks = FindDistancePeaks(flower);
  ASSERT_EQ(peaks.size(), 1u);
  EXPECT_LT(cv::norm(peaks[0] - cv::Point2d(60, 60)), 4.0);
  // A small bud on a neck is below min_peak_ratio of the flower: not a second flower.
  cv::Mat bud = cv::Mat::zeros(100, 160, CV_8UC1);
  cv::circle(bud, {50, 50}, 30, cv::Scalar(255), cv::FILLED);
  cv::circle(bud, {95, 50}, 7, cv::Scalar(255), cv::FILLED);
  cv::rectangle(bud, cv::Rect(75, 48, 15, 4), cv::Scalar(255), cv::FILLED);
  EXPECT_EQ(FindDistancePeaks(bud).size(), 1u);
  DistancePeakOptions loose;
  loose.min_peak_ratio = 0.1;
  EXPECT_EQ(FindDistancePeaks(bud, loose).size(), 2u);
  EXPECT_TRUE(FindDistancePeaks(cv::Mat::zeros(20, 20, CV_8UC1)).empty());
  EXPECT_TRUE(FindDistancePeaks(cv::Mat()).empty());
}

TEST(ScoreMask, CountsOnlyLabelledPixels) {
  const cv::Mat predicted = (cv::Mat_<uint8_t>(1, 6) << 255, 255, 0, 0, 255, 0);
  const cv::Mat truth = (cv::Mat_<uint8_t>(1, 6) << 255, 0, 255, 0, 255, 255);
  const cv::Mat ignore = (cv::Mat_<uint8_t>(1, 6) << 0, 0, 0, 0, 0, 1);
  const auto s = ScoreMask(predicted, truth, ignore);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->true_positives, 2);
  EXPECT_EQ(s->false_positives, 1);
  EXPECT_EQ(s->false_negatives, 1);
  EXPECT_EQ(s->true_negatives, 1);
  EXPECT_DOUBLE_EQ(s->precision, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(s->recall, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(s->f1, 2.0 / 3.0);
  const auto mean = MeanScores({*s, PixelScores{}});
  EXPECT_DOUBLE_EQ(mean.f1, 1.0 / 3.0);
  EXPECT_FALSE(ScoreMask(predicted, cv::Mat(2, 6, CV_8UC1)).ok());
}

}  // namespace
}  // namespace anthesis::vision
