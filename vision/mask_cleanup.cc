#include "vision/mask_cleanup.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"
#include "vision/internal/byte_words.h"
#include "vision/internal/components.h"

namespace anthesis::vision {

namespace {

cv::Mat Disc(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

}  // namespace

Status MaskCleanupOptions::Validate() const {
  if (open_radius_px < 0 || open_radius_px > 50 || close_radius_px < 0 || close_radius_px > 50) {
    return MakeError(ErrorCode::kInvalidArgument, "clean-up radii must be in [0, 50] px");
  }
  if (!(max_hole_fraction >= 0.0 && max_hole_fraction <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "max_hole_fraction must be in [0, 1]");
  }
  if (min_area_px < 0) return MakeError(ErrorCode::kInvalidArgument, "min_area_px must be >= 0");
  return Status::Ok();
}

namespace {

// A run of background pixels [x0, x1) on one row, and its union-find parent (run index).
struct BackgroundRun {
  int x0 = 0;
  int x1 = 0;
  int parent = 0;
};

int FindRoot(std::vector<BackgroundRun>& runs, int i) {
  while (runs[i].parent != i) {
    runs[i].parent = runs[runs[i].parent].parent;  // path halving
    i = runs[i].parent;
  }
  return i;
}

// Index of the first pixel at or after x (up to n) whose zero-ness differs from `zero`:
// eight pixels at a time while they are all alike.
int RunEnd(const uint8_t* row, int x, int n, bool zero) {
  constexpr uint64_t kLow = 0x0101010101010101ULL;
  constexpr uint64_t kHigh = 0x8080808080808080ULL;
  while (x + 8 <= n) {
    uint64_t v;
    std::memcpy(&v, row + x, 8);
    const bool has_zero_byte = ((v - kLow) & ~v & kHigh) != 0;
    if (zero ? v != 0 : has_zero_byte) break;
    x += 8;
  }
  while (x < n && (row[x] == 0) == zero) ++x;
  return x;
}

// The runs of background pixels enclosed by the mask (not 4-connected to the image border
// through background), each as (row, x0, x1). Background runs row by row, joined where they
// overlap on the row above; those touching the border are outside, the rest are holes: the
// same pixels as a flood of the background from a one-pixel frame around the mask, at the
// cost of the runs (a few per row) instead of the background's pixels.
struct HoleRun {
  int y = 0;
  int x0 = 0;
  int x1 = 0;
};

std::vector<HoleRun> EnclosedBackgroundRuns(const cv::Mat& mask) {
  const int rows = mask.rows;
  const int cols = mask.cols;
  std::vector<BackgroundRun> runs;
  std::vector<int> row_start(static_cast<size_t>(rows) + 1, 0);
  for (int y = 0; y < rows; ++y) {
    row_start[y] = static_cast<int>(runs.size());
    const uint8_t* m = mask.ptr<uint8_t>(y);
    int x = 0;
    while (x < cols) {
      if (m[x] != 0) {
        x = RunEnd(m, x, cols, false);
        continue;
      }
      const int x0 = x;
      x = RunEnd(m, x, cols, true);
      const int index = static_cast<int>(runs.size());
      runs.push_back({x0, x, index});
    }
  }
  row_start[rows] = static_cast<int>(runs.size());
  // One more run stands for the frame around the image: every run touching the border joins it.
  const int frame = static_cast<int>(runs.size());
  runs.push_back({0, 0, frame});
  auto unite = [&](int a, int b) {
    a = FindRoot(runs, a);
    b = FindRoot(runs, b);
    if (a != b) runs[std::max(a, b)].parent = std::min(a, b);
  };
  for (int y = 0; y < rows; ++y) {
    for (int i = row_start[y]; i < row_start[y + 1]; ++i) {
      if (y == 0 || y == rows - 1 || runs[i].x0 == 0 || runs[i].x1 == cols) unite(i, frame);
    }
    if (y == 0) continue;
    // Overlapping runs of rows y - 1 and y (each row's runs in x order): a merge walk.
    int a = row_start[y - 1];
    int b = row_start[y];
    while (a < row_start[y] && b < row_start[y + 1]) {
      if (runs[a].x0 < runs[b].x1 && runs[b].x0 < runs[a].x1) unite(a, b);
      if (runs[a].x1 < runs[b].x1) {
        ++a;
      } else {
        ++b;
      }
    }
  }
  std::vector<HoleRun> holes;
  const int outside = FindRoot(runs, frame);
  for (int y = 0; y < rows; ++y) {
    for (int i = row_start[y]; i < row_start[y + 1]; ++i) {
      if (FindRoot(runs, i) != outside) holes.push_back({y, runs[i].x0, runs[i].x1});
    }
  }
  return holes;
}

}  // namespace

void FillHoles(cv::Mat& mask, double max_hole_px) {
  const std::vector<HoleRun> runs = EnclosedBackgroundRuns(mask);
  if (runs.empty()) return;
  long hole_px = 0;
  for (const HoleRun& r : runs) hole_px += r.x1 - r.x0;
  // All holes together within the limit: fill them at once (the common case, no labelling).
  if (hole_px <= max_hole_px) {
    for (const HoleRun& r : runs) std::memset(mask.ptr<uint8_t>(r.y) + r.x0, 255, static_cast<size_t>(r.x1 - r.x0));
    return;
  }
  cv::Mat holes = cv::Mat::zeros(mask.size(), CV_8UC1);
  for (const HoleRun& r : runs) std::memset(holes.ptr<uint8_t>(r.y) + r.x0, 255, static_cast<size_t>(r.x1 - r.x0));
  cv::Mat labels;
  const auto stats = internal::LabelComponents(holes, 8, labels);
  std::vector<uint8_t> fill(stats.size(), 0);
  bool any = false;
  for (size_t i = 1; i < stats.size(); ++i) {
    fill[i] = stats[i].area <= max_hole_px ? 1 : 0;
    any = any || fill[i] != 0;
  }
  if (!any) return;
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (fill[l[x]] != 0) m[x] = 255;
    }
  }
}

void RemoveSmallComponents(cv::Mat& mask, int min_area_px) {
  if (min_area_px <= 1) return;
  cv::Mat labels;
  const auto stats = internal::LabelComponents(mask, 8, labels);
  std::vector<uint8_t> drop(stats.size(), 0);
  bool any = false;
  for (size_t i = 1; i < stats.size(); ++i) {
    drop[i] = stats[i].area < min_area_px ? 1 : 0;
    any = any || drop[i] != 0;
  }
  if (!any) return;
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (drop[l[x]] != 0) m[x] = 0;
    }
  }
}

void FillNearlyEnclosedHoles(cv::Mat& mask, int close_radius_px) {
  if (close_radius_px <= 0) return;
  // Closing is costly with a large disc; work at a reduced scale where the disc is ~4 px, and
  // bring back only the holes (they lie inside the flower, so the coarse edge does not leak).
  const double scale = std::min(1.0, 4.0 / close_radius_px);
  cv::Mat small = mask;
  if (scale < 1.0) cv::resize(mask, small, cv::Size(), scale, scale, cv::INTER_LINEAR);
  small = small > 0;
  const int r = std::max(1, static_cast<int>(std::lround(close_radius_px * scale)));
  cv::Mat padded;
  cv::copyMakeBorder(small, padded, r, r, r, r, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::morphologyEx(padded, padded, cv::MORPH_CLOSE, Disc(r));
  cv::Mat closed = padded(cv::Rect(r, r, small.cols, small.rows)).clone();
  cv::Mat filled = closed.clone();
  FillHoles(filled, static_cast<double>(filled.total()));
  cv::Mat holes = filled & ~closed;
  if (cv::countNonZero(holes) == 0) return;
  if (scale < 1.0) {
    cv::resize(holes, holes, mask.size(), 0, 0, cv::INTER_LINEAR);
    holes = holes > 127;
  }
  mask |= holes;
  // Fill what the coarse holes left enclosed at full resolution too.
  FillHoles(mask, static_cast<double>(mask.total()));
}

cv::Mat AddTouchingComponents(const cv::Mat& primary, const cv::Mat& secondary) {
  cv::Mat near_primary;
  cv::dilate(primary, near_primary, cv::Mat());  // 3x3: touching within one pixel
  return primary | KeepComponentsContaining(secondary, near_primary);
}

using internal::NonZeroBytesAt;

cv::Mat KeepComponentsContaining(const cv::Mat& mask, const cv::Mat& marker) {
  // A flood (8-connected) from each marker pixel in the mask, rather than labelling every
  // component of the whole image and scanning the labels twice: the same pixels, at the
  // cost of the kept components only (plus one scan for the seeds).
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_8UC1);
  const int rows = mask.rows;
  const int cols = mask.cols;
  std::vector<int> stack;
  for (int y = 0; y < rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const uint8_t* k = marker.ptr<uint8_t>(y);
    const uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      // Runs where the mask or the marker is empty (most of an image) skipped 8 pixels at a time.
      while (x + 8 <= cols) {
        if ((NonZeroBytesAt(m + x) & NonZeroBytesAt(k + x)) != 0) break;  // some pixel set in both
        x += 8;
      }
      if (x >= cols) break;
      if (m[x] == 0 || k[x] == 0 || o[x] != 0) continue;
      out.at<uint8_t>(y, x) = 255;
      stack.push_back(y * cols + x);
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        const int cy = i / cols;
        const int cx = i % cols;
        for (int ny = std::max(cy - 1, 0); ny <= std::min(cy + 1, rows - 1); ++ny) {
          const uint8_t* mr = mask.ptr<uint8_t>(ny);
          uint8_t* orow = out.ptr<uint8_t>(ny);
          for (int nx = std::max(cx - 1, 0); nx <= std::min(cx + 1, cols - 1); ++nx) {
            if (mr[nx] != 0 && orow[nx] == 0) {
              orow[nx] = 255;
              stack.push_back(ny * cols + nx);
            }
          }
        }
      }
    }
  }
  return out;
}

Expected<cv::Mat> CleanMask(const cv::Mat& mask, const MaskCleanupOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(CheckImage(mask, CV_8UC1, "mask"));
  try {
    cv::Mat out = mask != 0;
    if (options.open_radius_px > 0) {
      cv::morphologyEx(out, out, cv::MORPH_OPEN, Disc(options.open_radius_px));
    }
    if (options.close_radius_px > 0) {
      // OpenCV's default morphology border is neutral (it never dilates or erodes from
      // outside), so flowers at the image edge stay as they are.
      cv::morphologyEx(out, out, cv::MORPH_CLOSE, Disc(options.close_radius_px));
    }
    if (options.fill_holes) FillHoles(out, options.max_hole_fraction * static_cast<double>(out.total()));
    RemoveSmallComponents(out, options.min_area_px);
    return out;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("mask clean-up failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
