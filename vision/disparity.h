// Dense disparity of a rectified pair by census transform + Hamming cost (paper C, section 4):
// a local winner-takes-all mode (the paper's method, with optional cost aggregation) and a
// semi-global mode (SGM, 4 or 8 paths) that does better. Both refine to subpixel, check
// left-right consistency and mark invalid pixels. Vectorised, and split across the cores.
//
// Convention: the left image is the reference; a left pixel (x, y) matches the right pixel
// (x - d, y), d >= 0 in pixels. Output disparity maps are CV_32FC1 with +inf where invalid
// (Middlebury's PFM convention).
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::vision {

enum class DisparityMethod {
  kCensus,  // census + Hamming, box aggregation, winner-takes-all (local; paper C)
  kSgm,     // census + Hamming, semi-global aggregation along 4 or 8 paths
};
const char* DisparityMethodName(DisparityMethod method);  // "census", "sgm"
Expected<DisparityMethod> ParseDisparityMethod(const std::string& name);

enum class SubpixelFit {
  kNone,         // integer disparities
  kParabola,     // parabola through the costs at d-1, d, d+1
  kEquiangular,  // symmetric V through the same costs (suits L1-like costs such as Hamming)
};
const char* SubpixelFitName(SubpixelFit fit);  // "none", "parabola", "equiangular"
Expected<SubpixelFit> ParseSubpixelFit(const std::string& name);

struct DisparityOptions {
  DisparityMethod method = DisparityMethod::kSgm;
  int max_disparity = 63;     // largest disparity searched, px; the search covers min .. max
  int min_disparity = 0;      // smallest disparity searched, px (>= 0, < max): a known working
                              // range saves the work for the disparities it excludes
  int census_width = 9;       // census window, odd; width * height - 1 <= 64
  int census_height = 7;
  int aggregation_window = 5;  // census mode: odd box of Hamming costs summed per pixel
                               // (1 = pixel-wise WTA, the paper as published)
  SubpixelFit subpixel = SubpixelFit::kEquiangular;
  bool left_right_check = true;  // invalidate pixels whose right-image match disagrees
  int left_right_tolerance = 1;  // px; |d_left(x) - d_right(x - d)| allowed
  double uniqueness_ratio = 0.0;  // invalidate when best > (1 - ratio) * second best outside
                                  // d +- 1 (0 = off; OpenCV's uniquenessRatio is 100x this)
  int sgm_paths = 8;           // SGM: 4 (horizontal + vertical) or 8 (plus diagonals)
  int sgm_p1 = 12;             // SGM: penalty for a disparity change of 1, Hamming units
  int sgm_p2 = 120;            // SGM: penalty for larger changes, Hamming units (>= p1)
  int sgm_p2_intensity_scale = 8;  // SGM: > 0 lowers P2 across intensity steps of g grey levels
                                   // to P2 / (1 + g / scale) (depth edges are image edges)
  int sgm_subpixel_window = 5;  // SGM: fit the subpixel offset to box sums of the raw Hamming
                                // costs over this odd window (SGM's own sums are flattened near
                                // their minimum by P1 and bias the fit); 0 = fit the SGM sums
  int sgm_run_in_px = 16;      // SGM in ROIs (ComputeInRois*): columns and rows beyond the
                               // windows' context on each side of a ROI, where the paths start
                               // and settle before they reach it; 0..64
  bool median_filter = true;   // 3x3 median of the final map (removes isolated outliers)
  bool fill_invalid = false;   // then fill invalid pixels from the farther (smaller-disparity)
                               // of the nearest valid pixels left and right on the same row:
                               // a dense map, as occlusions are usually background
  int threads = 2;             // worker threads; 0 = all cores

  // The paper's method as published: pixel-wise census WTA, integer, no checks.
  static DisparityOptions PaperCensus(int max_disparity);

  Status Validate() const;
};

// Where the time went, in milliseconds of wall-clock time.
struct DisparityTimings {
  double census_ms = 0.0;       // census transform of both images
  double matching_ms = 0.0;     // costs, aggregation, winner-takes-all, subpixel, LR check
  double postprocess_ms = 0.0;  // median filter, filling
  double total_ms = 0.0;        // everything including input conversion
};

struct DisparityResult {
  cv::Mat disparity;  // CV_32FC1, px, left image's size; +inf where invalid (or outside ROIs)
  double density = 0.0;  // valid pixels / scored pixels (the whole image or the ROIs), 0..1
  DisparityTimings timings;
};

namespace internal {
struct DisparityWorkspace;
}

// A region of the left image with its own disparity range (within the matcher's; -1 = the
// matcher's own bound), e.g. a flower whose depth is roughly known already.
struct DisparityRoi {
  cv::Rect rect;
  int min_disparity = -1;
  int max_disparity = -1;
};

// Computes disparities with fixed options and keeps its working memory between calls: SGM on
// a 640x480 pair with 64 disparities needs ~45 MB, and fresh memory can cost more than the
// matching itself. Use one matcher per stream of pairs; not for concurrent calls.
class StereoMatcher {
 public:
  static Expected<StereoMatcher> Create(const DisparityOptions& options);
  StereoMatcher(StereoMatcher&&) noexcept;
  StereoMatcher& operator=(StereoMatcher&&) noexcept;
  ~StereoMatcher();

  // Disparity of a rectified pair (CV_8UC1 grey or CV_8UC3 BGR, same size and type).
  // Errors: empty or mismatched images, max_disparity >= width.
  Expected<DisparityResult> Compute(const cv::Mat& left, const cv::Mat& right);

  // Disparity only inside the given rectangles of the left image (flower ROIs): each ROI is
  // computed on a crop wide enough for the full disparity range, so its values match the
  // full-frame map up to path effects near the crop edges. Pixels outside every ROI are +inf;
  // density is over the ROI pixels. ROIs are clipped to the image; empty ones are an error.
  Expected<DisparityResult> ComputeInRois(const cv::Mat& left, const cv::Mat& right,
                                          const std::vector<cv::Rect>& rois);
  // The same, each ROI searching its own part of the disparity range.
  Expected<DisparityResult> ComputeInRois(const cv::Mat& left, const cv::Mat& right,
                                          const std::vector<DisparityRoi>& rois);
  // ComputeInRois writing into the caller's map instead of a new one (the locators gather
  // several calls' ROIs in one map: a +inf frame per call was a measurable part of their work).
  // `disparity` must be CV_32FC1 of the left image's size; each (clipped) ROI's values go over
  // what is there, later ROIs' over earlier ones', and pixels outside the ROIs keep theirs.
  // Returns the summed stage timings; no density is counted.
  Expected<DisparityTimings> ComputeInRoisInto(const cv::Mat& left, const cv::Mat& right,
                                               const std::vector<DisparityRoi>& rois, cv::Mat& disparity);

  const DisparityOptions& options() const { return options_; }

 private:
  explicit StereoMatcher(const DisparityOptions& options);
  internal::DisparityWorkspace& Workspace(size_t index);

  DisparityOptions options_;
  std::vector<std::unique_ptr<internal::DisparityWorkspace>> workspaces_;
};

// One-off versions of StereoMatcher::Compute / ComputeInRois (allocate their memory per call).
Expected<DisparityResult> ComputeDisparity(const cv::Mat& left, const cv::Mat& right,
                                           const DisparityOptions& options = {});
Expected<DisparityResult> ComputeDisparityInRois(const cv::Mat& left, const cv::Mat& right,
                                                 const std::vector<cv::Rect>& rois,
                                                 const DisparityOptions& options = {});

inline bool IsValidDisparity(float d) { return std::isfinite(d); }

// Sets every value of a CV_32FC1 map to +inf (invalid), faster than setTo for a whole frame.
void FillInvalidDisparity(cv::Mat& disparity);

// Share of finite values in a CV_32FC1 map (optionally only where mask != 0).
double DisparityDensity(const cv::Mat& disparity, const cv::Mat& mask = cv::Mat());

}  // namespace anthesis::vision
