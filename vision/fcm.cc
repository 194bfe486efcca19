#include "vision/fcm.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <opencv2/core.hpp>

#include "vision/image_checks.h"

namespace anthesis::vision {

namespace {

// Memberships of one value x to every centre (eq 4), written with squared distances:
// u_i = d_i^(-2/(m-1)) / sum_j d_j^(-2/(m-1)); a value on a centre belongs to it fully.
// Shared by both FCM variants so they compute bit-identical memberships for equal inputs.
inline void Memberships(double x, const std::vector<double>& centres, double exponent,
                        double* u) {
  const size_t c = centres.size();
  size_t zeros = 0;
  for (size_t i = 0; i < c; ++i) {
    if (x == centres[i]) ++zeros;
  }
  if (zeros > 0) {
    for (size_t i = 0; i < c; ++i) u[i] = x == centres[i] ? 1.0 / static_cast<double>(zeros) : 0.0;
    return;
  }
  double sum = 0.0;
  for (size_t i = 0; i < c; ++i) {
    const double d2 = (x - centres[i]) * (x - centres[i]);
    u[i] = std::pow(d2, exponent);
    sum += u[i];
  }
  for (size_t i = 0; i < c; ++i) u[i] /= sum;
}

// Initial centres spread evenly over the data's range.
std::vector<double> InitialCentres(int lo, int hi, int clusters) {
  std::vector<double> centres(clusters);
  for (int i = 0; i < clusters; ++i) {
    centres[i] = lo + (i + 0.5) * (hi - lo) / clusters;
  }
  return centres;
}

// Sort centres ascending and return the permutation (old index -> new index).
std::vector<int> SortCentres(std::vector<double>* centres) {
  const int c = static_cast<int>(centres->size());
  std::vector<int> order(c);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return (*centres)[a] < (*centres)[b]; });
  std::vector<double> sorted(c);
  std::vector<int> new_index(c);
  for (int r = 0; r < c; ++r) {
    sorted[r] = (*centres)[order[r]];
    new_index[order[r]] = r;
  }
  *centres = sorted;
  return new_index;
}

int ArgMax(const double* u, int c) {
  int best = 0;
  for (int i = 1; i < c; ++i) {
    if (u[i] > u[best]) best = i;
  }
  return best;
}

struct FcmRun {
  std::vector<double> centres;  // unsorted, in data units
  std::vector<double> u;        // memberships, value-major: u[j * c + i]
  int iterations = 0;
  bool converged = false;
  double objective = 0.0;
};

// The FCM iteration both variants share, so they do the same arithmetic: data values x with
// weights w (null = every value weighs 1: the pixel-wise FCM), centres started evenly over
// [lo, hi], then eq 3 and eq 4 in turn until the largest membership change < epsilon.
FcmRun RunFcm(const std::vector<double>& x, const std::vector<double>* w, int lo, int hi, const FcmOptions& options) {
  const int c = options.clusters;
  const size_t n = x.size();
  const double m = options.fuzziness;
  const double exponent = -1.0 / (m - 1.0);
  FcmRun run;
  run.centres = InitialCentres(lo, hi, c);
  run.u.resize(n * c);
  std::vector<double> u_new(n * c);
  auto weight = [w](size_t j) { return w == nullptr ? 1.0 : (*w)[j]; };
  for (size_t j = 0; j < n; ++j) Memberships(x[j], run.centres, exponent, &run.u[j * c]);
  for (int it = 0; it < options.max_iterations; ++it) {
    // Eq 3: centres as membership^m-weighted means.
    for (int i = 0; i < c; ++i) {
      double num = 0.0;
      double den = 0.0;
      for (size_t j = 0; j < n; ++j) {
        const double wj = std::pow(run.u[j * c + i], m) * weight(j);
        num += wj * x[j];
        den += wj;
      }
      if (den > 0.0) run.centres[i] = num / den;
    }
    // Eq 4: memberships, and the largest change.
    double delta = 0.0;
    for (size_t j = 0; j < n; ++j) {
      Memberships(x[j], run.centres, exponent, &u_new[j * c]);
      for (int i = 0; i < c; ++i) delta = std::max(delta, std::abs(u_new[j * c + i] - run.u[j * c + i]));
    }
    run.u.swap(u_new);
    run.iterations = it + 1;
    if (delta < options.epsilon) {
      run.converged = true;
      break;
    }
  }
  for (size_t j = 0; j < n; ++j) {
    for (int i = 0; i < c; ++i) {
      const double d = x[j] - run.centres[i];
      run.objective += std::pow(run.u[j * c + i], m) * d * d * weight(j);
    }
  }
  return run;
}

}  // namespace

Status FcmOptions::Validate() const {
  if (clusters < 2 || clusters > 16) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "FCM clusters must be in [2, 16], got " + std::to_string(clusters));
  }
  if (!std::isfinite(fuzziness) || fuzziness <= 1.0 || fuzziness > 10.0) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "FCM fuzziness m must be a number in (1, 10], got " + std::to_string(fuzziness));
  }
  if (!std::isfinite(epsilon) || epsilon <= 0.0 || epsilon >= 1.0) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "FCM epsilon must be a number in (0, 1), got " + std::to_string(epsilon));
  }
  if (max_iterations < 1 || max_iterations > 100000) {
    return MakeError(ErrorCode::kInvalidArgument, "FCM max_iterations must be in [1, 100000]");
  }
  return Status::Ok();
}

Expected<FcmResult> HistogramFcm(const Histogram256& histogram, const FcmOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  std::vector<int> levels;  // non-empty levels only: empty ones carry no weight
  for (int k = 0; k < 256; ++k) {
    if (!std::isfinite(histogram[k]) || histogram[k] < 0.0) {
      return MakeError(ErrorCode::kInvalidArgument, "histogram has a negative or non-finite count");
    }
    if (histogram[k] > 0.0) levels.push_back(k);
  }
  const int c = options.clusters;
  if (static_cast<int>(levels.size()) < c) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "image has " + std::to_string(levels.size()) +
                         " distinct grey levels, fewer than the " + std::to_string(c) +
                         " FCM clusters (uniform or nearly uniform image)");
  }
  const size_t n = levels.size();
  std::vector<double> x(n);
  std::vector<double> weights(n);
  for (size_t j = 0; j < n; ++j) {
    x[j] = levels[j];
    weights[j] = histogram[levels[j]];
  }
  FcmRun run = RunFcm(x, &weights, levels.front(), levels.back(), options);
  FcmResult result;
  result.iterations = run.iterations;
  result.converged = run.converged;
  result.objective = run.objective;
  std::vector<double>& centres = run.centres;
  const std::vector<double>& u = run.u;
  std::vector<int> raw_class(256, 0);
  for (size_t j = 0; j < n; ++j) raw_class[levels[j]] = ArgMax(&u[j * c], c);
  // Empty levels get the class of their nearest centre, so unseen values still label sensibly.
  for (int k = 0; k < 256; ++k) {
    if (histogram[k] > 0.0) continue;
    int best = 0;
    for (int i = 1; i < c; ++i) {
      if (std::abs(k - centres[i]) < std::abs(k - centres[best])) best = i;
    }
    raw_class[k] = best;
  }
  const std::vector<int> new_index = SortCentres(&centres);
  for (int k = 0; k < 256; ++k) result.level_class[k] = static_cast<uint8_t>(new_index[raw_class[k]]);
  result.centres = centres;
  return result;
}

Expected<PixelFcmResult> PixelFcm(const cv::Mat& grey, const FcmOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(grey, CV_8UC1, "grey image"));
  const int c = options.clusters;
  const size_t n = grey.total();
  std::vector<double> x;
  x.reserve(n);
  for (int y = 0; y < grey.rows; ++y) {
    const uint8_t* p = grey.ptr<uint8_t>(y);
    for (int col = 0; col < grey.cols; ++col) x.push_back(p[col]);
  }
  const auto [lo_it, hi_it] = std::minmax_element(x.begin(), x.end());
  std::vector<bool> present(256, false);
  int distinct = 0;
  for (double v : x) {
    if (!present[static_cast<int>(v)]) {
      present[static_cast<int>(v)] = true;
      ++distinct;
      if (distinct >= c) break;
    }
  }
  if (distinct < c) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "image has " + std::to_string(distinct) + " distinct grey levels, fewer than the " +
                         std::to_string(c) + " FCM clusters (uniform or nearly uniform image)");
  }
  FcmRun run = RunFcm(x, nullptr, static_cast<int>(*lo_it), static_cast<int>(*hi_it), options);
  PixelFcmResult result;
  result.iterations = run.iterations;
  result.converged = run.converged;
  result.objective = run.objective;
  std::vector<double>& centres = run.centres;
  const std::vector<double>& u = run.u;
  std::vector<int> raw(n);
  for (size_t j = 0; j < n; ++j) raw[j] = ArgMax(&u[j * c], c);
  const std::vector<int> new_index = SortCentres(&centres);
  result.centres = centres;
  result.labels.create(grey.size(), CV_8UC1);
  size_t j = 0;
  for (int y = 0; y < grey.rows; ++y) {
    uint8_t* out = result.labels.ptr<uint8_t>(y);
    for (int col = 0; col < grey.cols; ++col, ++j) out[col] = static_cast<uint8_t>(new_index[raw[j]]);
  }
  return result;
}

Expected<cv::Mat> LabelLevels(const cv::Mat& grey, const std::array<uint8_t, 256>& level_class) {
  ANTHESIS_RETURN_IF_ERROR(CheckImage(grey, CV_8UC1, "grey image"));
  cv::Mat lut(1, 256, CV_8UC1);
  for (int k = 0; k < 256; ++k) lut.at<uint8_t>(k) = level_class[k];
  cv::Mat labels;
  try {
    cv::LUT(grey, lut, labels);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("labelling failed: ") + e.what());
  }
  return labels;
}

}  // namespace anthesis::vision
