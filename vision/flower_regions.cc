#include "vision/flower_regions.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"
#include "vision/internal/components.h"

namespace anthesis::vision {

Status RegionOptions::Validate() const {
  if (min_area_px < 1) return MakeError(ErrorCode::kInvalidArgument, "min_area_px must be >= 1");
  if (!(max_area_fraction > 0.0 && max_area_fraction <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "max_area_fraction must be in (0, 1]");
  }
  return Status::Ok();
}

cv::Mat RegionMask(const RegionSet& set, int label, const cv::Rect& roi) {
  cv::Mat out;
  cv::compare(set.labels(roi), cv::Scalar(label), out, cv::CMP_EQ);
  return out;
}

std::vector<cv::Mat> SplitBySeeds(const cv::Mat& region_mask, const std::vector<cv::Point2d>& seeds) {
  const int rows = region_mask.rows;
  const int cols = region_mask.cols;
  cv::Mat dist;
  cv::distanceTransform(region_mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat labels(region_mask.size(), CV_32S, cv::Scalar(0));
  // Priority flood: always grow the pixel deepest inside the region next, from whichever
  // labelled neighbour reached it; labels meet at the necks (low distance). A bucket queue on
  // the distance quantised to 1/4 px keeps it linear in the region's size.
  constexpr double kBucketsPerPx = 4.0;
  double max_dist = 0.0;
  cv::minMaxLoc(dist, nullptr, &max_dist);
  const int top = static_cast<int>(max_dist * kBucketsPerPx) + 1;
  std::vector<std::vector<int>> buckets(top + 1);
  auto bucket_of = [&](int index) {
    return std::min(top, static_cast<int>(dist.at<float>(index / cols, index % cols) * kBucketsPerPx));
  };
  for (size_t s = 0; s < seeds.size(); ++s) {
    const int x = static_cast<int>(std::lround(seeds[s].x));
    const int y = static_cast<int>(std::lround(seeds[s].y));
    if (x < 0 || y < 0 || x >= cols || y >= rows || region_mask.at<uint8_t>(y, x) == 0) continue;
    if (labels.at<int>(y, x) != 0) continue;
    labels.at<int>(y, x) = static_cast<int>(s) + 1;
    buckets[bucket_of(y * cols + x)].push_back(y * cols + x);
  }
  constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  // Process from the deepest bucket down; a pixel pushed into a deeper bucket than the current
  // one (a neighbour deeper inside) is handled right away by going back up.
  int current = top;
  while (current >= 0) {
    if (buckets[current].empty()) {
      --current;
      continue;
    }
    const int index = buckets[current].back();
    buckets[current].pop_back();
    const int x = index % cols;
    const int y = index / cols;
    const int label = labels.at<int>(y, x);
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kDx[k];
      const int ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
      if (region_mask.at<uint8_t>(ny, nx) == 0 || labels.at<int>(ny, nx) != 0) continue;
      labels.at<int>(ny, nx) = label;
      const int b = bucket_of(ny * cols + nx);
      buckets[b].push_back(ny * cols + nx);
      current = std::max(current, b);
    }
  }
  std::vector<cv::Mat> parts;
  for (size_t s = 0; s < seeds.size(); ++s) parts.push_back(labels == static_cast<int>(s) + 1);
  return parts;
}

std::vector<cv::Mat> SplitBySizedSeeds(const cv::Mat& region_mask, const std::vector<cv::Point2d>& seeds,
                                       const std::vector<double>& radii) {
  const int rows = region_mask.rows;
  const int cols = region_mask.cols;
  cv::Mat labels(region_mask.size(), CV_32S, cv::Scalar(0));
  // Multi-source Dijkstra on the 8-neighbour grid; each seed's steps cost 1 / radius (x sqrt 2
  // diagonally), so a seed twice as large reaches twice as far for the same cost. A bucket
  // queue on the cost quantised to 1/32 of a radius keeps it linear in the region's size.
  constexpr double kBucketsPerRadius = 32.0;
  std::vector<float> cost(static_cast<size_t>(rows) * cols, std::numeric_limits<float>::infinity());
  std::vector<std::vector<int>> buckets(1);
  auto push = [&](int index, double c) {
    const size_t b = static_cast<size_t>(c * kBucketsPerRadius);
    if (b >= buckets.size()) buckets.resize(b + 1);
    buckets[b].push_back(index);
  };
  for (size_t s = 0; s < seeds.size() && s < radii.size(); ++s) {
    const int x = static_cast<int>(std::lround(seeds[s].x));
    const int y = static_cast<int>(std::lround(seeds[s].y));
    if (!(radii[s] > 0.0)) continue;
    if (x < 0 || y < 0 || x >= cols || y >= rows || region_mask.at<uint8_t>(y, x) == 0) continue;
    if (labels.at<int>(y, x) != 0) continue;
    labels.at<int>(y, x) = static_cast<int>(s) + 1;
    cost[static_cast<size_t>(y) * cols + x] = 0.f;
    push(y * cols + x, 0.0);
  }
  constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  constexpr double kStep[8] = {1, 1, 1, 1, 1.41421356, 1.41421356, 1.41421356, 1.41421356};
  std::vector<uint8_t> done(cost.size(), 0);
  for (size_t b = 0; b < buckets.size(); ++b) {
    // Entries may be added to this very bucket while it is processed: index, not iterate.
    for (size_t i = 0; i < buckets[b].size(); ++i) {
      const int index = buckets[b][i];
      if (done[index] != 0) continue;
      done[index] = 1;
      const int x = index % cols;
      const int y = index / cols;
      const int label = labels.at<int>(y, x);
      const double step = 1.0 / radii[label - 1];
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kDx[k];
        const int ny = y + kDy[k];
        if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
        const int n = ny * cols + nx;
        if (done[n] != 0 || region_mask.at<uint8_t>(ny, nx) == 0) continue;
        const double c = cost[index] + kStep[k] * step;
        if (c < cost[n]) {
          cost[n] = static_cast<float>(c);
          labels.at<int>(ny, nx) = label;
          push(n, c);
        }
      }
    }
    std::vector<int>().swap(buckets[b]);
  }
  std::vector<cv::Mat> parts;
  for (size_t s = 0; s < seeds.size(); ++s) parts.push_back(labels == static_cast<int>(s) + 1);
  return parts;
}

namespace {

// Sorts pixel indices (ascending on entry) by their distance d[i] > 0, largest first, ties in
// index order: std::stable_sort's order, by a stable LSD radix sort on the distances' bits
// (positive floats order as their bit patterns), four byte passes, linear in the pixels.
void SortByDistanceDescending(const float* d, std::vector<int>& order) {
  const size_t n = order.size();
  std::vector<uint32_t> keys(n);
  for (size_t i = 0; i < n; ++i) {
    uint32_t bits;
    std::memcpy(&bits, d + order[i], sizeof bits);
    keys[i] = ~bits;  // descending distance
  }
  std::vector<uint32_t> keys_out(n);
  std::vector<int> order_out(n);
  for (int shift = 0; shift < 32; shift += 8) {
    size_t count[257] = {};
    for (size_t i = 0; i < n; ++i) ++count[((keys[i] >> shift) & 0xFF) + 1];
    if (count[((keys[0] >> shift) & 0xFF) + 1] == n) continue;  // one byte value: already in order
    for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
    for (size_t i = 0; i < n; ++i) {
      const size_t to = count[(keys[i] >> shift) & 0xFF]++;
      keys_out[to] = keys[i];
      order_out[to] = order[i];
    }
    keys.swap(keys_out);
    order.swap(order_out);
  }
}

}  // namespace

std::vector<cv::Point2d> FindDistancePeaks(const cv::Mat& region_mask, const DistancePeakOptions& options) {
  std::vector<cv::Point2d> peaks;
  if (region_mask.empty()) return peaks;
  cv::Mat dist;
  cv::distanceTransform(region_mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  // The distances in a frame one pixel wider on every side (0: never processed), so each
  // pixel's 8 neighbours are at fixed offsets, without bounds checks.
  const int cols = dist.cols;
  const int width = cols + 2;
  std::vector<float> d(static_cast<size_t>(dist.rows + 2) * width, 0.f);
  std::vector<int> order;  // padded indices, ascending: the image's index order
  order.reserve(static_cast<size_t>(cv::countNonZero(region_mask)));
  for (int y = 0; y < dist.rows; ++y) {
    const float* row = dist.ptr<float>(y);
    float* out = d.data() + static_cast<size_t>(y + 1) * width + 1;
    const int base = (y + 1) * width + 1;
    for (int x = 0; x < cols; ++x) {
      if (row[x] > 0.f) {
        out[x] = row[x];
        order.push_back(base + x);
      }
    }
  }
  if (order.empty()) return peaks;
  SortByDistanceDescending(d.data(), order);
  // Union-find over the pixels processed so far, highest first: each component remembers its
  // maximum (pixel and height); where two meet, the lower one's rise above the meeting level
  // is its persistence.
  std::vector<int> parent(d.size(), -1);
  std::vector<int> peak_of(d.size(), -1);  // for roots: the pixel of the component's maximum
  std::vector<float> height(d.size(), 0.f);  // for roots: d at that pixel
  auto find = [&](int i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];
      i = parent[i];
    }
    return i;
  };
  const double top = d[order.front()];
  const double min_height = std::max(options.min_peak_px, options.min_peak_ratio * top);
  std::vector<int> significant;
  auto qualifies = [&](double h, double level) {
    return h >= min_height && h - level >= std::max(options.min_rise_px, options.min_rise_fraction * h);
  };
  // The neighbours (dx, dy) = (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1).
  const int offset[8] = {1, -1, width, -width, width + 1, 1 - width, width - 1, -width - 1};
  for (const int p : order) {
    const float level = d[p];
    parent[p] = p;
    peak_of[p] = p;
    height[p] = level;
    // p's root, kept as the unions go (it is the higher of the two each time), instead of a
    // find from p per neighbour: the same roots, unions and comparisons.
    int a = p;
    float height_a = level;
    for (int k = 0; k < 8; ++k) {
      const int q = p + offset[k];
      if (parent[q] < 0) continue;
      const int b = find(q);
      if (a == b) continue;
      // The component with the lower maximum ends here, at level d[p].
      const float height_b = height[b];
      const bool a_higher = height_a >= height_b;
      const int high = a_higher ? a : b;
      const int low = a_higher ? b : a;
      if (qualifies(a_higher ? height_b : height_a, level)) significant.push_back(peak_of[low]);
      parent[low] = high;
      a = high;
      if (!a_higher) height_a = height_b;
    }
  }
  // The component that absorbed all others ends at level 0 (with equal maxima it need not be
  // the one of order.front()).
  if (top >= options.min_peak_px) significant.push_back(peak_of[find(order.front())]);
  std::stable_sort(significant.begin(), significant.end(), [&d](int a, int b) { return d[a] > d[b]; });
  for (const int s : significant) peaks.emplace_back(s % width - 1, s / width - 1);
  return peaks;
}

bool DescribeRegion(const cv::Mat& part_mask, const cv::Point& offset, int label, FlowerRegion* region) {
  const cv::Moments m = cv::moments(part_mask, true);
  if (m.m00 <= 0.0) return false;
  cv::Mat padded;
  cv::copyMakeBorder(part_mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(padded, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return false;
  size_t longest = 0;
  for (size_t c = 1; c < contours.size(); ++c) {
    if (contours[c].size() > contours[longest].size()) longest = c;
  }
  region->label = label;
  region->area_px = static_cast<int>(m.m00);
  region->centroid = {m.m10 / m.m00 + offset.x, m.m01 / m.m00 + offset.y};
  region->bbox = cv::boundingRect(part_mask) + offset;
  region->contour = std::move(contours[longest]);
  for (auto& p : region->contour) p += offset - cv::Point(1, 1);
  return true;
}

Expected<RegionSet> ExtractFlowerRegions(const cv::Mat& mask, const RegionOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(mask, CV_8UC1, "mask"));
  try {
    RegionSet set;
    const auto stats = internal::LabelComponents(mask, 8, set.labels);
    const double max_area = options.max_area_fraction * static_cast<double>(mask.total());
    for (size_t i = 1; i < stats.size(); ++i) {
      FlowerRegion region;
      region.label = static_cast<int>(i);
      region.bbox = stats[i].bbox();
      region.area_px = stats[i].area;
      region.centroid = stats[i].centroid();
      region.touches_border = region.bbox.x == 0 || region.bbox.y == 0 ||
                              region.bbox.br().x == mask.cols || region.bbox.br().y == mask.rows;
      if (region.area_px < options.min_area_px || region.area_px > max_area) continue;
      if (options.drop_border_touching && region.touches_border) continue;
      // Outer contour from a padded crop, so regions on the border still close their contour.
      cv::Mat crop;
      cv::copyMakeBorder(RegionMask(set, region.label, region.bbox), crop, 1, 1, 1, 1, cv::BORDER_CONSTANT,
                         cv::Scalar(0));
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(crop, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      size_t longest = 0;
      for (size_t c = 1; c < contours.size(); ++c) {
        if (contours[c].size() > contours[longest].size()) longest = c;
      }
      if (contours.empty()) continue;
      region.contour = std::move(contours[longest]);
      for (auto& p : region.contour) p += region.bbox.tl() - cv::Point(1, 1);
      set.regions.push_back(std::move(region));
    }
    return set;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("region extraction failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
