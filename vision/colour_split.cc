#include "vision/colour_split.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

#include <opencv2/imgproc.hpp>

namespace anthesis::vision {

namespace {

struct Sample {
  float s;  // saturation
  float h;  // hue_weight x hue
  int index;  // y * cols + x in the region mask
};

// The largest 8-connected component of a 0/255 mask (empty mask when there is none).
cv::Mat LargestComponent(const cv::Mat& mask) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  int best = 0;
  int best_area = 0;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area > best_area) {
      best_area = area;
      best = i;
    }
  }
  if (best == 0) return cv::Mat::zeros(mask.size(), CV_8UC1);
  return labels == best;
}

// Share of `inner`'s pixels inside the filled outer outline of `outer`.
double NestedShare(const cv::Mat& outer, const cv::Mat& inner) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(outer.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  cv::Mat filled = cv::Mat::zeros(outer.size(), CV_8UC1);
  cv::drawContours(filled, contours, -1, cv::Scalar(255), cv::FILLED);
  const int inner_area = cv::countNonZero(inner);
  if (inner_area == 0) return 0.0;
  return cv::countNonZero(filled & inner) / static_cast<double>(inner_area);
}

// 2-means of the samples (saturation, weighted hue), started from the two halves along their
// principal axis, and the clusters' Fisher separation along the line through their centres.
struct TwoMeansResult {
  bool ok = false;          // false: a cluster emptied (not separable)
  double separation = 0.0;  // (m1 - m0)^2 / (v0 + v1) along the centres' line
  double smaller = 0.0;     // the smaller cluster's sample count
};

TwoMeansResult TwoMeans(const std::vector<Sample>& samples, std::vector<uint8_t>* cluster_out) {
  TwoMeansResult out;
  if (samples.size() < 2) return out;
  double ms = 0.0, mh = 0.0;
  for (const auto& q : samples) {
    ms += q.s;
    mh += q.h;
  }
  const double n = static_cast<double>(samples.size());
  ms /= n;
  mh /= n;
  double css = 0.0, chh = 0.0, csh = 0.0;
  for (const auto& q : samples) {
    css += (q.s - ms) * (q.s - ms);
    chh += (q.h - mh) * (q.h - mh);
    csh += (q.s - ms) * (q.h - mh);
  }
  const double theta = 0.5 * std::atan2(2.0 * csh, css - chh);
  std::array<cv::Point2d, 2> centre = {cv::Point2d(ms - std::cos(theta), mh - std::sin(theta)),
                                       cv::Point2d(ms + std::cos(theta), mh + std::sin(theta))};
  std::vector<uint8_t>& cluster = *cluster_out;
  cluster.assign(samples.size(), 0);
  {
    std::vector<double> proj(samples.size());
    for (size_t i = 0; i < samples.size(); ++i) {
      proj[i] = (samples[i].s - ms) * std::cos(theta) + (samples[i].h - mh) * std::sin(theta);
    }
    std::vector<double> sorted = proj;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (size_t i = 0; i < samples.size(); ++i) cluster[i] = proj[i] > median ? 1 : 0;
  }
  // Each pass assigns the samples to the nearer centre and sums the new clusters for the next
  // pass's centres (the same sums, in the same order, as a separate pass would make).
  std::array<double, 2> sum_s = {0.0, 0.0}, sum_h = {0.0, 0.0}, count = {0.0, 0.0};
  for (size_t i = 0; i < samples.size(); ++i) {
    sum_s[cluster[i]] += samples[i].s;
    sum_h[cluster[i]] += samples[i].h;
    count[cluster[i]] += 1.0;
  }
  constexpr int kIterations = 12;
  for (int it = 0; it < kIterations; ++it) {
    if (count[0] == 0.0 || count[1] == 0.0) return out;
    centre = {cv::Point2d(sum_s[0], sum_h[0]) / count[0], cv::Point2d(sum_s[1], sum_h[1]) / count[1]};
    sum_s = {0.0, 0.0};
    sum_h = {0.0, 0.0};
    count = {0.0, 0.0};
    bool changed = false;
    for (size_t i = 0; i < samples.size(); ++i) {
      const double s = samples[i].s;
      const double h = samples[i].h;
      const double d0s = s - centre[0].x, d0h = h - centre[0].y;
      const double d1s = s - centre[1].x, d1h = h - centre[1].y;
      const uint8_t c = d1s * d1s + d1h * d1h < d0s * d0s + d0h * d0h ? 1 : 0;
      changed = changed || c != cluster[i];
      cluster[i] = c;
      sum_s[c] += s;
      sum_h[c] += h;
      count[c] += 1.0;
    }
    if (!changed) break;
  }
  // Fisher separation along the centres' line.
  const cv::Point2d axis = centre[1] - centre[0];
  const double gap = std::hypot(axis.x, axis.y);
  if (!(gap > 0.0)) return out;
  const cv::Point2d u = axis / gap;
  std::array<double, 2> mean = {0.0, 0.0}, square = {0.0, 0.0};
  count = {0.0, 0.0};
  for (size_t i = 0; i < samples.size(); ++i) {
    const double p = samples[i].s * u.x + samples[i].h * u.y;
    mean[cluster[i]] += p;
    square[cluster[i]] += p * p;
    count[cluster[i]] += 1.0;
  }
  if (count[0] == 0.0 || count[1] == 0.0) return out;
  double variance = 0.0;
  for (int c = 0; c < 2; ++c) {
    mean[c] /= count[c];
    variance += std::max(0.0, square[c] / count[c] - mean[c] * mean[c]);
  }
  out.ok = true;
  out.separation = (mean[1] - mean[0]) * (mean[1] - mean[0]) / std::max(variance, 1e-9);
  out.smaller = std::min(count[0], count[1]);
  return out;
}

}  // namespace

Status ColourSplitOptions::Validate() const {
  const bool ok = std::isfinite(hue_weight) && hue_weight >= 0.0 && hue_weight <= 100.0 && min_value >= 0 &&
                  min_value <= 255 && std::isfinite(min_separation) && min_separation >= 0.0 &&
                  std::isfinite(min_share) && min_share > 0.0 && min_share <= 0.5 && open_px >= 0 && open_px <= 10 &&
                  std::isfinite(max_nested) && max_nested >= 0.0 && max_nested <= 1.0 && pretest_stride >= 1 &&
                  pretest_stride <= 64 && std::isfinite(pretest_share) && pretest_share >= 0.0 && pretest_share <= 1.0;
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "colour split options out of range (hue weight in [0, 100], min value 0-255, separation >= 0, "
                     "share in (0, 0.5], opening 0-10 px, nested share in [0, 1], pretest stride 1-64, pretest share in "
                     "[0, 1])");
  }
  return Status::Ok();
}

ColourSplit SplitByColour(const cv::Mat& image_bgr, const cv::Mat& region_mask_in, const cv::Rect& roi,
                          const ColourSplitOptions& options) {
  ColourSplit result;
  const cv::Mat region_mask = region_mask_in.isContinuous() ? region_mask_in : region_mask_in.clone();
  if (image_bgr.empty() || image_bgr.type() != CV_8UC3 || region_mask.empty() || region_mask.type() != CV_8UC1 ||
      roi.size() != region_mask.size() || (roi & cv::Rect(0, 0, image_bgr.cols, image_bgr.rows)) != roi) {
    return result;
  }
  // Float HSV (hue in degrees, saturation and value in [0, 1]): 8-bit hue has 2-degree steps,
  // about a flower's own hue spread, and a split between two steps would look bimodal.
  cv::Mat hsv;
  image_bgr(roi).convertTo(hsv, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(hsv, hsv, cv::COLOR_BGR2HSV);
  const float min_value = static_cast<float>(options.min_value) / 255.f;
  const int rows = region_mask.rows;
  const int cols = region_mask.cols;
  std::vector<Sample> samples;
  int region_area = 0;
  const float hue_weight = static_cast<float>(options.hue_weight);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* m = region_mask.ptr<uint8_t>(y);
    const cv::Vec3f* p = hsv.ptr<cv::Vec3f>(y);
    for (int x = 0; x < cols; ++x) {
      if (m[x] == 0) continue;
      ++region_area;
      if (p[x][2] < min_value) continue;
      samples.push_back({255.f * p[x][1], hue_weight * 0.5f * p[x][0], y * cols + x});
    }
  }
  const double min_part = options.min_share * region_area;
  if (samples.size() < 2 || samples.size() < 2.0 * min_part) return result;

  // Cost: most regions are one flower; a subsample that is far from separated ends it here.
  if (options.pretest_stride > 1) {
    std::vector<Sample> subsample;
    subsample.reserve(samples.size() / static_cast<size_t>(options.pretest_stride) + 1);
    for (size_t i = 0; i < samples.size(); i += static_cast<size_t>(options.pretest_stride)) {
      subsample.push_back(samples[i]);
    }
    std::vector<uint8_t> sub_cluster;
    const TwoMeansResult pretest = TwoMeans(subsample, &sub_cluster);
    if (!pretest.ok || pretest.separation < options.pretest_share * options.min_separation) {
      result.separation = pretest.ok ? pretest.separation : 0.0;
      return result;
    }
  }
  std::vector<uint8_t> cluster;
  const TwoMeansResult clusters = TwoMeans(samples, &cluster);
  if (!clusters.ok) return result;
  result.separation = clusters.separation;
  result.share = clusters.smaller / static_cast<double>(samples.size());
  if (result.separation < options.min_separation || clusters.smaller < min_part) return result;

  // Each cluster's largest core after the opening.
  std::array<cv::Mat, 2> core;
  const int side = 2 * options.open_px + 1;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(side, side));
  for (int c = 0; c < 2; ++c) {
    cv::Mat mask = cv::Mat::zeros(region_mask.size(), CV_8UC1);
    for (size_t i = 0; i < samples.size(); ++i) {
      if (cluster[i] == c) mask.data[samples[i].index] = 255;
    }
    if (options.open_px > 0) cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
    core[c] = LargestComponent(mask);
    if (cv::countNonZero(core[c]) < 0.5 * min_part) return result;
  }
  // The rest of the region goes to the geodesically nearer core (breadth-first, 8 neighbours).
  cv::Mat labels = cv::Mat::zeros(region_mask.size(), CV_8UC1);
  std::deque<int> queue;
  for (int c = 0; c < 2; ++c) {
    for (int i = 0; i < rows * cols; ++i) {
      if (core[c].data[i] != 0 && labels.data[i] == 0) {
        labels.data[i] = static_cast<uint8_t>(c + 1);
        queue.push_back(i);
      }
    }
  }
  constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    const int x = i % cols, y = i / cols;
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
      const int j = ny * cols + nx;
      if (region_mask.data[j] == 0 || labels.data[j] != 0) continue;
      labels.data[j] = labels.data[i];
      queue.push_back(j);
    }
  }
  std::vector<cv::Mat> parts = {labels == 1, labels == 2};
  for (const auto& part : parts) {
    if (cv::countNonZero(part) < min_part) return result;
  }
  if (NestedShare(parts[0], parts[1]) > options.max_nested || NestedShare(parts[1], parts[0]) > options.max_nested) {
    return result;
  }
  result.parts = std::move(parts);
  return result;
}

}  // namespace anthesis::vision
