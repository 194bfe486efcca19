// Paper H: flowers located from the two views of a binocular head, by stamen centroids, dense
// refinement and guided matching (see flower_locator.h).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/flower_locator.h"
#include "vision/grey_transform.h"
#include "vision/internal/components.h"
#include "vision/internal/detection_steps.h"
#include "vision/internal/locator_common.h"
#include "vision/internal/parallel.h"

namespace anthesis::vision {

using internal::CovarianceInLeft;
using internal::FromDetection;
using internal::kPi;
using internal::MonocularAxis;
using internal::MonocularAxisOf;
using internal::NearestOnAxis;
using internal::RectifiedRay;
using internal::TiltDeg;

namespace {

cv::Mat StamenLabels(const DetectionResult& d, cv::Size size);

// A yellow disc found near a detection that has no stamen region of its own
// (LocatorOptions::stamen_near_stamenless).
struct NearbyStamen {
  cv::Point2d centroid;  // image px
  int area_px = 0;
  cv::Rect box;          // image px
  cv::Mat pixels;        // box-sized CV_8UC1: its pixels (255)
};

// Smallest nearby disc taken (px): fewer yellow pixels are a glint or a sliver of a neighbour.
constexpr int kMinNearbyStamenPx = 12;
// A disc fills pi / 4 of its box; a half-hidden one less. Sparser or longer blobs are no disc.
constexpr double kMinNearbyStamenFill = 0.45;
constexpr double kMaxNearbyStamenAspect = 2.5;
// How far outside the detection's outline the disc's centroid may lie, in disc radii (a disc
// and a lit fragment of its petals are a petal length apart: about 1.5-3.5 disc radii).
constexpr double kNearbyStamenReachRadii = 4.0;

// For each detection of `d` without a stamen region (and an outline), the nearest compact
// yellow disc around it (within its box's size, yellowness above the detector's stamen level)
// that no detection's stamen region holds; one disc goes to one detection only, the nearest.
Expected<std::vector<std::optional<NearbyStamen>>> StamensNearStamenless(const cv::Mat& image, const DetectionResult& d,
                                                                         const StamenOptions& o) {
  std::vector<std::optional<NearbyStamen>> found(d.flowers.size());
  std::vector<double> distance_of(d.flowers.size(), 0.0);
  if (image.type() != CV_8UC3) return found;
  const cv::Rect frame(0, 0, image.cols, image.rows);
  const bool have_mask = !d.stamen_mask.empty() && d.stamen_mask.size() == image.size();
  try {
    for (size_t i = 0; i < d.flowers.size(); ++i) {
      const FlowerDetection& f = d.flowers[i];
      if (f.stamen_centroid || f.contour.size() < 3) continue;
      const int m = std::max(f.bbox.width, f.bbox.height);
      const cv::Rect window = cv::Rect(f.bbox.x - m, f.bbox.y - m, f.bbox.width + 2 * m, f.bbox.height + 2 * m) & frame;
      if (window.width < 3 || window.height < 3) continue;
      auto yellow = ComputeGrey(image(window), GreyTransform::kYellowness);
      if (!yellow.ok()) return yellow.error();
      cv::Mat mask = *yellow > o.min_yellowness;
      if (have_mask) mask.setTo(0, d.stamen_mask(window) != 0);  // other flowers' stamens
      if (o.open_radius_px > 0) {
        const int r = o.open_radius_px;
        cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                         cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
      }
      // The fast labelling (internal::LabelComponents: OpenCV's with-stats call is ~10x slower);
      // the same labels, areas, boxes and centroids.
      cv::Mat labels;
      const std::vector<internal::ComponentStats> stats = internal::LabelComponents(mask, 8, labels);
      const int n = static_cast<int>(stats.size());
      int best = 0;
      double best_distance = 0.0;
      for (int c = 1; c < n; ++c) {
        const int area = stats[c].area;
        const cv::Rect box = stats[c].bbox();
        if (area < kMinNearbyStamenPx || area < kMinNearbyStamenFill * box.width * box.height) continue;
        if (std::max(box.width, box.height) > kMaxNearbyStamenAspect * std::min(box.width, box.height)) continue;
        const cv::Point2d centroid = stats[c].centroid();
        const cv::Point2f centre(static_cast<float>(centroid.x + window.x), static_cast<float>(centroid.y + window.y));
        const double outside = std::max(0.0, -cv::pointPolygonTest(f.contour, centre, true));
        if (outside > kNearbyStamenReachRadii * std::sqrt(area / kPi) + 2.0) continue;
        if (best == 0 || outside < best_distance || (outside == best_distance && area > stats[best].area)) {
          best = c;
          best_distance = outside;
        }
      }
      if (best == 0) continue;
      NearbyStamen s;
      s.area_px = stats[best].area;
      const cv::Rect local = stats[best].bbox();
      s.box = local + window.tl();
      s.pixels = labels(local) == best;
      const cv::Point2d centroid = stats[best].centroid();
      s.centroid = cv::Point2d(centroid.x + window.x, centroid.y + window.y);
      found[i] = std::move(s);
      distance_of[i] = best_distance;
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("stamen search near a detection failed: ") + e.what());
  }
  // One disc, one detection: fragments of one flower find the same disc; the nearest keeps it.
  for (size_t a = 0; a < found.size(); ++a) {
    for (size_t b = a + 1; b < found.size() && found[a]; ++b) {
      if (!found[b] || (found[a]->box & found[b]->box).empty()) continue;
      const double radius = std::sqrt(std::max(found[a]->area_px, found[b]->area_px) / kPi);
      if (std::hypot(found[a]->centroid.x - found[b]->centroid.x, found[a]->centroid.y - found[b]->centroid.y) > radius) {
        continue;
      }
      if (distance_of[b] < distance_of[a] ||
          (distance_of[b] == distance_of[a] && d.flowers[b].contour.size() > d.flowers[a].contour.size())) {
        found[a].reset();
      } else {
        found[b].reset();
      }
    }
  }
  return found;
}

// Stamen pixels labelled by flower (CV_16UC1): the detector's stamen mask inside each flower's
// outline, or a small disc around the feature point when there is no mask; then the nearby
// discs of stamenless detections (`nearby`, per detection, may be empty) with their ids.
cv::Mat StamenLabels(const DetectionResult& d, cv::Size size,
                     const std::vector<std::optional<NearbyStamen>>& nearby) {
  cv::Mat labels = StamenLabels(d, size);
  for (size_t i = 0; i < nearby.size() && i < d.flowers.size(); ++i) {
    if (!nearby[i]) continue;
    const cv::Rect box = nearby[i]->box & cv::Rect(0, 0, labels.cols, labels.rows);
    if (box != nearby[i]->box) continue;
    labels(box).setTo(cv::Scalar(d.flowers[i].id), nearby[i]->pixels);
  }
  return labels;
}

// Stamen pixels labelled by flower (CV_16UC1): the detector's stamen mask inside each flower's
// outline, or a small disc around the feature point when there is no mask.
cv::Mat StamenLabels(const DetectionResult& d, cv::Size size) {
  if (d.stamen_mask.empty() || d.stamen_mask.size() != size) {
    cv::Mat discs(size, CV_16UC1, cv::Scalar(0));
    for (const FlowerDetection& f : d.flowers) {
      const cv::Point2d c = f.stamen_centroid ? *f.stamen_centroid : f.pistil;
      const int r = std::max(3, static_cast<int>(std::sqrt(std::max(f.stamen_area_px, 1) / kPi)));
      cv::circle(discs, cv::Point(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y))), r,
                 cv::Scalar(f.id), cv::FILLED);
    }
    return discs;
  }
  return internal::MaskedLabelImage(d, size, d.stamen_mask);
}

// The label most common in a (2r+1)^2 neighbourhood of p (0 = none).
int LabelNear(const cv::Mat& labels, const Eigen::Vector2d& p, int r) {
  const int cx = static_cast<int>(std::lround(p.x()));
  const int cy = static_cast<int>(std::lround(p.y()));
  std::map<int, int> votes;
  for (int y = cy - r; y <= cy + r; ++y) {
    for (int x = cx - r; x <= cx + r; ++x) {
      if (x < 0 || y < 0 || x >= labels.cols || y >= labels.rows) continue;
      const int v = labels.at<uint16_t>(y, x);
      if (v != 0) ++votes[v];
    }
  }
  int best = 0;
  int best_votes = 0;
  for (const auto& [v, n] : votes) {
    if (n > best_votes) {
      best = v;
      best_votes = n;
    }
  }
  return best;
}

// The detection whose own stamen lies at p: the stamen label there, when p is near that
// detection's feature point (a detection's outline may take in a neighbour's stamen, which
// is then another flower). 0: none.
int OwnStamenAt(const cv::Mat& stamen_labels, const Eigen::Vector2d& p, const std::vector<StereoFeature>& features,
                const std::vector<int>& feature_detection, const DetectionResult& detections) {
  const int id = LabelNear(stamen_labels, p, 2);
  if (id == 0) return 0;
  for (size_t k = 0; k < features.size(); ++k) {
    if (detections.flowers[feature_detection[k]].id != id) continue;
    const double radius = features[k].area_px > 0.0 ? std::sqrt(features[k].area_px / kPi) : 4.0;
    return (features[k].centroid_px - p).norm() <= std::max(6.0, 1.5 * radius) ? id : 0;
  }
  return id;  // a detection without a feature point: its stamen all the same
}

// Guided matching searches only for stamens of at least this many pixels: a few stamen pixels
// peeking past a leaf give a patch of mostly leaf, which matches the leaf.
constexpr int kMinGuidedStamenPx = 20;

// Share of the pixels labelled `id` in the reference view whose colour in the other view at
// x + shift_px (same row, +-1 px) looks alike: 3x3 means (against sensor noise), grey level
// and chromaticity within the second-view tolerances. Most of a stamen half hidden in one
// view still agrees; a stamen landing on petals or leaves does not. 0 when nothing is compared.
// `box`: where the label's pixels are (LabelBoxes), so the search does not scan the image.
double ColourAgreement(const cv::Mat& reference, const cv::Mat& other, const cv::Mat& labels, int id, double shift_px,
                       const cv::Rect& box, const LocatorOptions& o) {
  if (reference.type() != CV_8UC3 || other.type() != CV_8UC3) return 0.0;
  auto mean3x3 = [](const cv::Mat& image, int x, int y, double out[3]) {
    out[0] = out[1] = out[2] = 0.0;
    for (int dy = -1; dy <= 1; ++dy) {
      const cv::Vec3b* row = image.ptr<cv::Vec3b>(y + dy);
      for (int dx = -1; dx <= 1; ++dx) {
        for (int c = 0; c < 3; ++c) out[c] += row[x + dx][c] / 9.0;
      }
    }
  };
  auto alike = [&](const double a[3], const double b[3]) {
    const double sa = a[0] + a[1] + a[2];
    const double sb = b[0] + b[1] + b[2];
    if (std::abs(sa - sb) / 3.0 > o.second_view_tolerance + o.second_view_gain * std::max(sa, sb) / 3.0) return false;
    double chroma = 0.0;
    if (sa > 0.0 && sb > 0.0) {
      for (int c = 0; c < 3; ++c) chroma += std::abs(a[c] / sa - b[c] / sb);
    }
    return chroma <= o.second_view_max_chromaticity_diff;
  };
  const int shift = static_cast<int>(std::lround(shift_px));
  int compared = 0;
  int agreeing = 0;
  for (int y = std::max(1, box.y); y + 1 < labels.rows && y < box.y + box.height; ++y) {
    const uint16_t* l = labels.ptr<uint16_t>(y);
    for (int x = std::max(1, box.x); x + 1 < labels.cols && x < box.x + box.width; ++x) {
      if (l[x] != id) continue;
      const int xo = x + shift;
      if (xo < 2 || xo + 2 >= other.cols) continue;
      ++compared;
      double a[3];
      mean3x3(reference, x, y, a);
      for (int dx = -1; dx <= 1; ++dx) {
        double b[3];
        mean3x3(other, xo + dx, y, b);
        if (alike(a, b)) {
          ++agreeing;
          break;
        }
      }
    }
  }
  return compared >= kMinGuidedStamenPx / 2 ? static_cast<double>(agreeing) / compared : 0.0;
}
constexpr double kMinColourAgreement = 0.5;  // most of the stamen must agree

// Whether a stamen box lies within its own size of the image border: a disc or flower cut by the
// frame, whose edges and centroid are not the disc's, and where a dense refinement has half a window.
bool NearBorder(const cv::Rect& b, cv::Size image) {
  if (b.empty()) return false;  // unknown (e.g. true key points): not known to be cut
  const int margin = std::max(b.width, b.height);
  return b.x < margin || b.y < margin || b.x + b.width + margin > image.width || b.y + b.height + margin > image.height;
}

// The feature with its stamen's top and bottom edge rows in rectified pixels (at the centroid's
// column), for the matcher's part-hidden rule; left NaN without a stamen box or near the border.
template <typename ToRectified>
StereoFeature WithEdgeRows(StereoFeature feature, const FlowerDetection& f, cv::Size image, ToRectified to_rectified) {
  if (!f.stamen_centroid || f.stamen_bbox.empty() || NearBorder(f.stamen_bbox, image)) return feature;
  const double x = f.stamen_centroid->x;
  feature.top_px = to_rectified(Eigen::Vector2d(x, f.stamen_bbox.y)).y();
  feature.bottom_px = to_rectified(Eigen::Vector2d(x, f.stamen_bbox.y + f.stamen_bbox.height - 1)).y();
  return feature;
}

}  // namespace

Expected<PairDetections> DetectFlowersInPair(const cv::Mat& left, const cv::Mat& right,
                                             const DetectorOptions& left_options, const DetectorOptions& right_options) {
  // Both views' frame-wide steps on the two cores, then all their regions on both, largest
  // first: the cores stay busy however unequal the views are.
  auto found = internal::DetectFlowersOnCores({left, right}, {&left_options, &right_options}, 2);
  if (!found.ok()) return found.error();
  return PairDetections{std::move((*found)[0]), std::move((*found)[1])};
}


Expected<LocateResult> FlowerLocator::LocateBinocular(const cv::Mat& left, const cv::Mat& right,
                                                      DetectionResult* left_detections,
                                                      DetectionResult* right_detections) {
  Stopwatch watch;
  // Both views' detections on the two cores, and beside their frame-wide steps the pair's
  // rectification and grey versions (they do not depend on the detections).
  RectifiedPair rectified;
  Status rectify_status = Status::Ok();
  auto rectify = [&]() {
    if (left.empty() || right.empty() || left.size() != right.size()) return;  // LocateBinocularDetected says why
    rectify_status = stereo_.Rectify(left, right, rectified.left, rectified.right);
    if (rectify_status.ok()) rectify_status = MakeGreyPair(rectified.left, rectified.right, true, rectified.grey);
  };
  auto detections =
      internal::DetectFlowersOnCores({left, right}, {&options_.detector, &right_detector_}, 2, {rectify});
  if (!detections.ok()) return detections.error();
  const double detect_ms = watch.ElapsedMs();
  // Without it (bad input, a failed rectification) the stereo stage rectifies, or says why not.
  const bool have_rectified = rectify_status.ok() && !rectified.left.empty();
  auto result = LocateBinocularDetected(left, right, (*detections)[0], (*detections)[1],
                                        have_rectified ? &rectified : nullptr);
  if (!result.ok()) return result;
  result->timings.detect_ms = detect_ms;
  result->timings.total_ms = watch.ElapsedMs();
  if (left_detections != nullptr) *left_detections = std::move((*detections)[0]);
  if (right_detections != nullptr) *right_detections = std::move((*detections)[1]);
  return result;
}

Expected<LocateResult> FlowerLocator::LocateBinocular(const cv::Mat& left, const cv::Mat& right,
                                                      const DetectionResult& left_found,
                                                      const DetectionResult& right_found) {
  return LocateBinocularDetected(left, right, left_found, right_found, nullptr);
}

Expected<LocateResult> FlowerLocator::LocateBinocularDetected(const cv::Mat& left, const cv::Mat& right,
                                                              const DetectionResult& left_found,
                                                              const DetectionResult& right_found,
                                                              const RectifiedPair* rectified) {
  Stopwatch total;
  LocateResult result;
  result.right_detections = static_cast<int>(right_found.flowers.size());
  const cv::Size size(stereo_.image_size());
  if (left.empty() || right.empty() || left.size() != right.size()) {
    return MakeError(ErrorCode::kInvalidArgument, "left and right images must be non-empty and of one size");
  }
  // Stamenless chrysanthemum detections take a nearby yellow disc as their stamen
  // (LocatorOptions::stamen_near_stamenless): in copies of the detections, only when one is found.
  std::vector<std::optional<NearbyStamen>> left_nearby;
  std::vector<std::optional<NearbyStamen>> right_nearby;
  DetectionResult left_with_nearby;
  DetectionResult right_with_nearby;
  const DetectionResult* left_used = &left_found;
  const DetectionResult* right_used = &right_found;
  if (options_.stamen_near_stamenless && options_.detector.species == Species::kChrysanthemum) {
    auto with_nearby = [&](const cv::Mat& image, const DetectionResult& found,
                           std::vector<std::optional<NearbyStamen>>& nearby, DetectionResult& copy,
                           const DetectionResult*& used) -> Status {
      auto discs = StamensNearStamenless(image, found, options_.detector.stamen);
      if (!discs.ok()) return discs.error();
      if (std::none_of(discs->begin(), discs->end(), [](const auto& n) { return n.has_value(); })) return Status::Ok();
      nearby = std::move(*discs);
      copy = found;
      for (size_t i = 0; i < nearby.size(); ++i) {
        if (!nearby[i]) continue;
        FlowerDetection& f = copy.flowers[i];
        f.stamen_centroid = nearby[i]->centroid;
        f.stamen_area_px = nearby[i]->area_px;
        f.stamen_bbox = nearby[i]->box;
      }
      used = &copy;
      return Status::Ok();
    };
    // The two views on the two cores (each job writes its own view's variables only).
    Status status[2] = {Status::Ok(), Status::Ok()};
    internal::ParallelJobs(2, internal::WorkerCount(options_.disparity.threads, 2), [&](int view) {
      status[view] = view == 0 ? with_nearby(left, left_found, left_nearby, left_with_nearby, left_used)
                               : with_nearby(right, right_found, right_nearby, right_with_nearby, right_used);
    });
    ANTHESIS_RETURN_IF_ERROR(status[0]);
    ANTHESIS_RETURN_IF_ERROR(status[1]);
  }
  const DetectionResult& left_detections = *left_used;
  const DetectionResult& right_detections = *right_used;
  // Feature points: the stamen centroid (chrysanthemum) or the pistil, in rectified pixels.
  auto feature = [](const FlowerDetection& f, Eigen::Vector2d& px, double& area) {
    if (f.stamen_centroid) {
      px = Eigen::Vector2d(f.stamen_centroid->x, f.stamen_centroid->y);
      area = f.stamen_area_px;
      return true;
    }
    if (f.pistil_found) {
      px = Eigen::Vector2d(f.pistil.x, f.pistil.y);
      area = 0.0;
      return true;
    }
    return false;
  };
  Stopwatch stage;
  std::vector<StereoFeature> lf;
  std::vector<int> lf_of;  // feature -> left detection index
  std::vector<Eigen::Vector2d> left_feature_px(left_detections.flowers.size(), Eigen::Vector2d::Constant(std::nan("")));
  for (size_t i = 0; i < left_detections.flowers.size(); ++i) {
    Eigen::Vector2d px;
    double area = 0.0;
    if (!feature(left_detections.flowers[i], px, area)) continue;
    left_feature_px[i] = px;
    lf.push_back(WithEdgeRows({stereo_.LeftToRectified(px), area}, left_detections.flowers[i], left.size(),
                              [&](const Eigen::Vector2d& p) { return stereo_.LeftToRectified(p); }));
    lf_of.push_back(static_cast<int>(i));
  }
  std::vector<StereoFeature> rf;
  std::vector<int> rf_of;
  std::vector<Eigen::Vector2d> right_feature_px(right_detections.flowers.size(), Eigen::Vector2d::Constant(std::nan("")));
  for (size_t j = 0; j < right_detections.flowers.size(); ++j) {
    Eigen::Vector2d px;
    double area = 0.0;
    if (!feature(right_detections.flowers[j], px, area)) continue;
    right_feature_px[j] = px;
    rf.push_back(WithEdgeRows({stereo_.RightToRectified(px), area}, right_detections.flowers[j], right.size(),
                              [&](const Eigen::Vector2d& p) { return stereo_.RightToRectified(p); }));
    rf_of.push_back(static_cast<int>(j));
  }
  result.timings.rectify_ms = stage.ElapsedMs();
  stage.Restart();
  auto matches = MatchStereoFeatures(lf, rf, options_.matching);
  if (!matches.ok()) return matches.error();

  // Per left feature: the right feature and the disparity to triangulate with.
  std::vector<int> final_right(lf.size(), -1);
  std::vector<double> final_disparity(lf.size(), std::nan(""));
  std::vector<bool> dense(lf.size(), false);
  std::vector<double> dense_sigma(lf.size(), std::nan(""));
  for (size_t k = 0; k < lf.size(); ++k) {
    if (matches->left[k].status == MatchStatus::kMatched) {
      final_right[k] = matches->left[k].right;
      final_disparity[k] = matches->left[k].disparity_px;
    }
  }
  std::vector<MatchMethod> method(lf.size(), MatchMethod::kNone);
  for (size_t k = 0; k < lf.size(); ++k) {
    if (final_right[k] >= 0) method[k] = MatchMethod::kCentroid;
  }
  cv::Mat left_rect;
  cv::Mat right_rect;
  struct DenseGuess {
    double disparity_px = std::nan("");
    double sigma_px = std::nan("");
  };
  std::vector<std::optional<DenseGuess>> left_dense(lf.size());  // unmatched stamens' dense disparity
  // The rectified pair and stamen labels (by detection id), made once for the dense
  // refinement and guided matching.
  cv::Mat left_stamens;
  cv::Mat right_stamens;
  auto rectify_once = [&]() -> Status {
    if (!left_rect.empty()) return Status::Ok();
    if (rectified != nullptr) {
      left_rect = rectified->left;
      right_rect = rectified->right;
    } else {
      ANTHESIS_RETURN_IF_ERROR(stereo_.Rectify(left, right, left_rect, right_rect));
    }
    // Both views' labels on the two cores.
    internal::ParallelJobs(2, internal::WorkerCount(options_.disparity.threads, 2), [&](int view) {
      if (view == 0) {
        left_stamens = stereo_.RectifyLeftMask(StamenLabels(left_detections, left.size(), left_nearby));
      } else {
        right_stamens = stereo_.RectifyRightMask(StamenLabels(right_detections, right.size(), right_nearby));
      }
    });
    return Status::Ok();
  };
  // The rectified pair in grey, for the matcher passes (made beside the detections, or here once).
  GreyPair own_grey;
  const GreyPair* grey = rectified != nullptr ? &rectified->grey : nullptr;
  auto grey_once = [&]() -> Expected<const GreyPair*> {
    ANTHESIS_RETURN_IF_ERROR(rectify_once());
    if (grey == nullptr) {
      ANTHESIS_RETURN_IF_ERROR(MakeGreyPair(left_rect, right_rect, false, own_grey));
      grey = &own_grey;
    }
    return grey;
  };
  // Guided patch searches of features along their epipolar lines, spread over the cores (each
  // reads the rectified pair alone): search i of `searches`, in order.
  struct PatchSearch {
    bool left_to_right = true;
    Eigen::Vector2d point_px;
    double radius_px = 0.0;
    double min_disparity_px = 0.0;
    double max_disparity_px = 0.0;
  };
  auto search_patches = [&](const std::vector<PatchSearch>& searches) -> Expected<std::vector<GuidedMatch>> {
    std::vector<std::optional<Expected<GuidedMatch>>> found(searches.size());
    if (!searches.empty()) ANTHESIS_RETURN_IF_ERROR(rectify_once());
    const int n = static_cast<int>(searches.size());
    internal::ParallelJobs(n, internal::WorkerCount(options_.disparity.threads, n), [&](int i) {
      const PatchSearch& q = searches[static_cast<size_t>(i)];
      found[static_cast<size_t>(i)] =
          q.left_to_right ? GuidedEpipolarMatch(left_rect, right_rect, q.point_px, q.radius_px, q.min_disparity_px,
                                                q.max_disparity_px, EpipolarDirection::kLeftToRight, options_.guided)
                          : GuidedEpipolarMatch(right_rect, left_rect, q.point_px, q.radius_px, q.min_disparity_px,
                                                q.max_disparity_px, EpipolarDirection::kRightToLeft, options_.guided);
    });
    std::vector<GuidedMatch> out;
    for (auto& f : found) {
      if (!f->ok()) return f->error();
      out.push_back(std::move(**f));
    }
    return out;
  };
  // Where each stamen label lies, found when first needed (ColourAgreement's search area).
  std::optional<std::map<int, cv::Rect>> left_stamen_boxes;
  std::optional<std::map<int, cv::Rect>> right_stamen_boxes;
  auto stamen_boxes = [&](const cv::Mat& labels) -> const std::map<int, cv::Rect>& {
    auto& boxes = &labels == &left_stamens ? left_stamen_boxes : right_stamen_boxes;
    if (!boxes) boxes = internal::LabelBoxes(labels);
    return *boxes;
  };
  // Ties of the centroid matcher, broken by the stamen's patch (LocatorOptions::patch_tie_break):
  // the patch's unique best place on the line, where the stamen looks alike, on one of the
  // left feature's free candidates. Two ties choosing one right stamen are both left as they were.
  // Ambiguous features whose every candidate a broken tie took: unmatched now, open to the
  // dense landing and guided matching like any unmatched feature.
  std::vector<bool> tie_lost(lf.size(), false);
  if (options_.patch_tie_break) {
    struct TieChoice {
      int k;
      int j;
      double disparity_px;
    };
    std::vector<TieChoice> choices;
    std::vector<bool> right_taken(rf.size(), false);
    for (int j : final_right) {
      if (j >= 0) right_taken[j] = true;
    }
    std::vector<size_t> tied;
    std::vector<PatchSearch> tie_searches;
    for (size_t k = 0; k < lf.size(); ++k) {
      const FeatureMatch& m = matches->left[k];
      if (!m.tie || m.candidates.empty() || !(lf[k].area_px >= kMinGuidedStamenPx)) continue;
      tied.push_back(k);
      tie_searches.push_back({true, lf[k].centroid_px, std::sqrt(lf[k].area_px / kPi), options_.matching.min_disparity_px,
                              options_.matching.max_disparity_px});
    }
    auto tie_patches = search_patches(tie_searches);
    if (!tie_patches.ok()) return tie_patches.error();
    for (size_t t = 0; t < tied.size(); ++t) {
      const size_t k = tied[t];
      const FeatureMatch& m = matches->left[k];
      const GuidedMatch* g = &(*tie_patches)[t];
      if (g->status != MatchStatus::kMatched) continue;
      const int id = left_detections.flowers[lf_of[k]].id;
      const auto& boxes = stamen_boxes(left_stamens);
      const auto box = boxes.find(id);
      if (box == boxes.end() ||
          ColourAgreement(left_rect, right_rect, left_stamens, id, -g->disparity_px, box->second, options_) <
              kMinColourAgreement) {
        continue;
      }
      int nearest = -1;
      double nearest_distance = 0.0;
      for (int j : m.candidates) {
        if (right_taken[j]) continue;
        const double distance = (rf[j].centroid_px - g->other_px).norm();
        const double radius = rf[j].area_px > 0.0 ? std::sqrt(rf[j].area_px / kPi) : 4.0;
        if (distance > std::max(6.0, 1.5 * radius)) continue;
        if (nearest < 0 || distance < nearest_distance) {
          nearest = j;
          nearest_distance = distance;
        }
      }
      if (nearest >= 0) choices.push_back({static_cast<int>(k), nearest, g->disparity_px});
    }
    for (size_t a = 0; a < choices.size(); ++a) {
      const bool shared = std::any_of(choices.begin(), choices.end(), [&](const TieChoice& c) {
        return &c != &choices[a] && c.j == choices[a].j;
      });
      if (shared) continue;
      // The disparity-gradient limit against every centroid match, as for guided matches.
      const TieChoice& c = choices[a];
      const Eigen::Vector2d right_px = lf[c.k].centroid_px - Eigen::Vector2d(c.disparity_px, 0.0);
      bool keeps_limit = true;
      for (size_t k = 0; k < lf.size() && keeps_limit; ++k) {
        if (final_right[k] < 0 || method[k] != MatchMethod::kCentroid) continue;
        const Eigen::Vector2d matched_right = lf[k].centroid_px - Eigen::Vector2d(final_disparity[k], 0.0);
        keeps_limit = DisparityGradient(lf[c.k].centroid_px, right_px, lf[k].centroid_px, matched_right) <=
                      options_.matching.max_disparity_gradient;
      }
      if (!keeps_limit) continue;
      final_right[c.k] = c.j;
      final_disparity[c.k] = c.disparity_px;
      method[c.k] = MatchMethod::kPatchTie;
      right_taken[c.j] = true;
    }
    for (size_t k = 0; k < lf.size(); ++k) {
      const FeatureMatch& m = matches->left[k];
      if (final_right[k] >= 0 || m.status != MatchStatus::kAmbiguous || m.candidates.empty()) continue;
      tie_lost[k] = std::all_of(m.candidates.begin(), m.candidates.end(), [&](int j) { return right_taken[j]; });
    }
  }
  if (options_.refine_with_disparity && !lf.empty()) {
    ANTHESIS_RETURN_IF_ERROR(rectify_once());
    const cv::Mat& left_labels = left_stamens;
    const cv::Mat& right_labels = right_stamens;
    const cv::Rect frame(0, 0, left_rect.cols, left_rect.rows);
    std::vector<DisparityRoi> rois;
    std::vector<int> roi_feature;
    for (size_t k = 0; k < lf.size(); ++k) {
      const int id = left_detections.flowers[lf_of[k]].id;
      // The stamen's rectified pixels near its centroid.
      const cv::Point c(static_cast<int>(std::lround(lf[k].centroid_px.x())), static_cast<int>(std::lround(lf[k].centroid_px.y())));
      const cv::Rect search = cv::Rect(c.x - 60, c.y - 60, 121, 121) & frame;
      if (search.empty()) continue;
      const cv::Mat own = left_labels(search) == id;
      if (cv::countNonZero(own) < 3) continue;
      const cv::Rect box = cv::boundingRect(own) + search.tl();
      DisparityRoi roi{box, -1, -1};
      if (final_right[k] >= 0) {
        // 2 * window disparities around it (16 for the default 8: one 256-bit vector).
        const int window = static_cast<int>(std::lround(options_.refine_window_px));
        roi.min_disparity = std::max(0, static_cast<int>(std::floor(final_disparity[k])) - window + 1);
        roi.max_disparity = roi.min_disparity + 2 * window - 1;
      }
      if (roi.max_disparity >= 0 && roi.max_disparity <= std::max(roi.min_disparity, options_.disparity.min_disparity)) continue;
      rois.push_back(roi);
      roi_feature.push_back(static_cast<int>(k));
    }
    if (!rois.empty()) {
      std::vector<int> roi_ids;
      for (int k : roi_feature) roi_ids.push_back(left_detections.flowers[lf_of[k]].id);
      auto pair_grey = grey_once();
      if (!pair_grey.ok()) return pair_grey.error();
      auto d = RoiDisparity(left_rect, right_rect, left_labels, rois, roi_ids, *pair_grey);
      if (!d.ok()) return d.error();
      std::vector<bool> right_taken(rf.size(), false);
      for (int j : final_right) {
        if (j >= 0) right_taken[j] = true;
      }
      std::map<int, int> right_feature_of_id;
      for (size_t j = 0; j < rf_of.size(); ++j) right_feature_of_id[right_detections.flowers[rf_of[j]].id] = static_cast<int>(j);
      for (size_t r = 0; r < rois.size(); ++r) {
        const int k = roi_feature[r];
        const int id = left_detections.flowers[lf_of[k]].id;
        const cv::Rect& box = rois[r].rect;
        auto region = RobustRegionDisparity((*d)(box), left_labels(box) == id, options_.region_depth);
        if (!region.ok()) continue;
        if (final_right[k] >= 0) {
          final_disparity[k] = region->disparity_px;  // the window was around the centroid match
          dense[k] = true;
          dense_sigma[k] = region->sigma_px;
          continue;
        }
        // Where does the stamen land in the right view? A right stamen there is its partner.
        const Eigen::Vector2d landing = lf[k].centroid_px - Eigen::Vector2d(region->disparity_px, 0.0);
        const int right_id = LabelNear(right_labels, landing, 2);
        const auto it = right_feature_of_id.find(right_id);
        if (right_id == 0 && region->disparity_px > options_.disparity.min_disparity + 1.0 &&
            region->disparity_px < options_.disparity.max_disparity - 1.0) {
          left_dense[k] = DenseGuess{region->disparity_px, region->sigma_px};  // for guided matching
        }
        if (right_id == 0 || it == right_feature_of_id.end() || right_taken[it->second]) continue;
        // As for guided matches: the landing must be that detection's own stamen (its outline
        // may take in a neighbour's), and most of the stamen must look alike there (a stamen
        // the right view does not see gets its surroundings' disparity, which may land on
        // another flower's stamen).
        if (OwnStamenAt(right_labels, landing, rf, rf_of, right_detections) != right_id) continue;
        // A right stamen cut by the frame (WithEdgeRows' border rule) has no whole disc to land on.
        if (NearBorder(right_detections.flowers[rf_of[it->second]].stamen_bbox, right.size())) continue;
        final_right[k] = it->second;
        right_taken[it->second] = true;
        final_disparity[k] = region->disparity_px;
        dense[k] = true;
        dense_sigma[k] = region->sigma_px;
        method[k] = MatchMethod::kDense;
      }
    }
  }

  // Guided matching: the flowers only one view's detector found, searched for along their
  // epipolar lines in the other view: by their patch (NCC), or where that fails (the other
  // view sees part of the stamen only) by the dense disparity of their stamen, when most of
  // its pixels look alike in the other view there.
  std::vector<GuidedMatch> left_guided(lf.size());   // reason empty: not tried
  std::vector<bool> left_guided_ok(lf.size(), false);
  std::vector<int> left_guided_right_id(lf.size(), -1);  // the right detection it landed on
  struct RightGuided {
    int feature = -1;  // right feature searched for
    GuidedMatch match;
  };
  std::vector<RightGuided> right_guided;
  if (options_.guided_matching && !(lf.empty() && rf.empty())) {
    ANTHESIS_RETURN_IF_ERROR(rectify_once());
    // A landing on a right stamen is a landing on that detection (outlines overlap where
    // flowers do: the stamen says whose it is).
    const double lo = options_.matching.min_disparity_px;
    const double hi = options_.matching.max_disparity_px;
    auto radius_of = [](const FlowerDetection& f, double area) {
      if (area > 0.0) return std::sqrt(area / kPi);
      return std::clamp(0.25 * f.ellipse.semi_minor_px, 3.0, 15.0);
    };
    // Decides a guided match from the patch search and the dense disparity (if any) of the
    // stamen with label `id` in `stamens` (the searched-for view), shift sign: the other
    // view's x = x + sign * d.
    auto decide = [&](GuidedMatch g, const std::optional<DenseGuess>& dense_guess, const cv::Mat& reference,
                      const cv::Mat& other, const cv::Mat& stamens, int id, const Eigen::Vector2d& point, double sign) {
      if (g.status == MatchStatus::kMatched && dense_guess && std::abs(dense_guess->disparity_px - g.disparity_px) > 3.0) {
        g.status = MatchStatus::kAmbiguous;
        char text[128];
        std::snprintf(text, sizeof text, "its patch (d %.1f px) and its dense disparity (%.1f px) disagree", g.disparity_px,
                      dense_guess->disparity_px);
        g.reason = text;
        return g;
      }
      if (g.status == MatchStatus::kAmbiguous) return g;
      const bool by_patch = g.status == MatchStatus::kMatched;
      if (!by_patch && !dense_guess) return g;
      const double disparity = by_patch ? g.disparity_px : dense_guess->disparity_px;
      const Eigen::Vector2d landing = by_patch ? g.other_px : Eigen::Vector2d(point + Eigen::Vector2d(sign * disparity, 0.0));
      // The partner must lie in the other view, and most of the stamen must look alike there
      // (a patch of petals or leaves may match, the stamen's colour tells).
      const double margin = options_.guided.min_half_patch_px;
      const bool inside = landing.x() >= margin && landing.x() <= other.cols - 1 - margin;
      const std::map<int, cv::Rect>& boxes = stamen_boxes(stamens);
      const auto box = boxes.find(id);
      const double agreement = inside && box != boxes.end()
                                   ? ColourAgreement(reference, other, stamens, id, sign * disparity, box->second, options_)
                                   : 0.0;
      if (!inside || agreement < kMinColourAgreement) {
        char text[128];
        std::snprintf(text, sizeof text, "%s at d %.1f px: %s", by_patch ? "its patch match" : "its dense disparity",
                      disparity, inside ? "its stamen does not look alike there" : "outside the other view");
        g.status = MatchStatus::kUnmatched;
        g.reason += (g.reason.empty() ? "" : "; ") + std::string(text);
        return g;
      }
      g.status = MatchStatus::kMatched;
      g.reason.clear();
      g.disparity_px = disparity;
      g.other_px = landing;
      return g;
    };
    std::vector<bool> right_taken(rf.size(), false);
    for (int j : final_right) {
      if (j >= 0) right_taken[j] = true;
    }
    std::map<int, int> right_feature_of_id;
    for (size_t j = 0; j < rf_of.size(); ++j) right_feature_of_id[right_detections.flowers[rf_of[j]].id] = static_cast<int>(j);
    std::vector<int> landed_feature(lf.size(), -1);
    // The unmatched left features' patch searches first (on the cores), then their decisions in
    // order. In the same batch (so the cores share one list, not two short ones) the searches of
    // every right feature still free that the right-only pass below may need: those a left
    // guided match lands on are searched in vain, the rest are the right-only pass's own.
    std::vector<size_t> searched;
    std::vector<PatchSearch> left_searches;
    for (size_t k = 0; k < lf.size(); ++k) {
      if (final_right[k] >= 0 || (matches->left[k].status != MatchStatus::kUnmatched && !tie_lost[k])) continue;
      if (lf[k].area_px > 0.0 && lf[k].area_px < kMinGuidedStamenPx) {
        left_guided[k].reason = "too small a stamen to search for";
        continue;
      }
      searched.push_back(k);
      left_searches.push_back({true, lf[k].centroid_px, radius_of(left_detections.flowers[lf_of[k]], lf[k].area_px), lo, hi});
    }
    std::vector<int> right_search_of(rf.size(), -1);  // right feature -> its search in the batch
    for (size_t j = 0; j < rf.size(); ++j) {
      if (right_taken[j] || (rf[j].area_px > 0.0 && rf[j].area_px < kMinGuidedStamenPx)) continue;
      right_search_of[j] = static_cast<int>(left_searches.size());
      left_searches.push_back({false, rf[j].centroid_px, radius_of(right_detections.flowers[rf_of[j]], rf[j].area_px), lo, hi});
    }
    auto left_patches = search_patches(left_searches);
    if (!left_patches.ok()) return left_patches.error();
    for (size_t t = 0; t < searched.size(); ++t) {
      const size_t k = searched[t];
      const FlowerDetection& f = left_detections.flowers[lf_of[k]];
      left_guided[k] = decide((*left_patches)[t], left_dense[k], left_rect, right_rect, left_stamens, f.id,
                              lf[k].centroid_px, -1.0);
      if (left_guided[k].status != MatchStatus::kMatched) continue;
      const int id_there = OwnStamenAt(right_stamens, left_guided[k].other_px, rf, rf_of, right_detections);
      if (id_there != 0) {
        const auto it = right_feature_of_id.find(id_there);
        if (it != right_feature_of_id.end() && right_taken[it->second]) {
          left_guided[k].status = MatchStatus::kUnmatched;
          left_guided[k].reason = "it lands on right flower #" + std::to_string(id_there) + ", matched to another flower";
          continue;
        }
        if (it != right_feature_of_id.end()) landed_feature[k] = it->second;
        left_guided_right_id[k] = id_there;
      }
      left_guided_ok[k] = true;
    }
    // The right-only stamens' dense disparity: the matcher on the mirrored, swapped pair
    // (x_left = x_right + d there becomes x_right' = x_left' - d).
    std::vector<int> right_open;
    for (size_t j = 0; j < rf.size(); ++j) {
      if (!right_taken[j] && std::find(landed_feature.begin(), landed_feature.end(), static_cast<int>(j)) == landed_feature.end()) {
        right_open.push_back(static_cast<int>(j));
      }
    }
    // Their patches first; the dense disparity only for those the patch did not find.
    std::vector<std::optional<GuidedMatch>> right_patch(rf.size());
    for (int j : right_open) {
      if (right_search_of[j] >= 0) right_patch[j] = std::move((*left_patches)[right_search_of[j]]);
    }
    std::vector<int> right_dense_wanted;
    for (int j : right_open) {
      if (right_patch[j] && right_patch[j]->status == MatchStatus::kUnmatched) right_dense_wanted.push_back(j);
    }
    std::vector<std::optional<DenseGuess>> right_dense(rf.size());
    if (options_.refine_with_disparity && !right_dense_wanted.empty()) {
      cv::Mat mirrored_left;
      cv::Mat mirrored_right;
      cv::Mat mirrored_labels;
      auto pair_grey = grey_once();
      if (!pair_grey.ok()) return pair_grey.error();
      // Only the rows the matcher reads are mirrored (the rest left 0): each stamen's search
      // window (rows +-60 around its centroid) and beyond it the crops' context, fine (census,
      // aggregation, SGM run-in) and coarse (at half size, doubled, and the 2x2 downsizing).
      const DisparityOptions& fine = options_.disparity;
      const DisparityOptions& coarse = coarse_matcher_.options();
      const int margin = std::max(fine.census_height / 2 + fine.aggregation_window / 2 + 2 + 16,
                                  2 * (coarse.census_height / 2 + coarse.aggregation_window / 2 + 2) + 2) + 2;
      int band_top = right_rect.rows;
      int band_bottom = 0;
      for (int j : right_dense_wanted) {
        const int y = static_cast<int>(std::lround(rf[j].centroid_px.y()));
        band_top = std::min(band_top, y - 60 - margin);
        band_bottom = std::max(band_bottom, y + 61 + margin);
      }
      band_top = std::clamp(band_top, 0, right_rect.rows);
      band_bottom = std::clamp(band_bottom, band_top, right_rect.rows);
      try {
        auto mirror = [&](const cv::Mat& from, cv::Mat& to) {
          to.create(from.size(), from.type());
          to.rowRange(0, band_top).setTo(0);
          to.rowRange(band_bottom, to.rows).setTo(0);
          cv::Mat band = to.rowRange(band_top, band_bottom);
          if (band_bottom > band_top) cv::flip(from.rowRange(band_top, band_bottom), band, 1);
        };
        mirror((*pair_grey)->right, mirrored_left);
        mirror((*pair_grey)->left, mirrored_right);
        mirror(right_stamens, mirrored_labels);
      } catch (const cv::Exception& e) {
        return MakeError(ErrorCode::kInternal, std::string("mirroring the pair failed: ") + e.what());
      }
      const int w = right_rect.cols;
      const cv::Rect frame(0, 0, w, right_rect.rows);
      std::vector<DisparityRoi> rois;
      std::vector<int> ids;
      std::vector<int> roi_feature;
      for (int j : right_dense_wanted) {
        const int id = right_detections.flowers[rf_of[j]].id;
        const Eigen::Vector2d c(w - 1 - rf[j].centroid_px.x(), rf[j].centroid_px.y());
        const cv::Point p(static_cast<int>(std::lround(c.x())), static_cast<int>(std::lround(c.y())));
        const cv::Rect search = cv::Rect(p.x - 60, p.y - 60, 121, 121) & frame;
        if (search.empty()) continue;
        const cv::Mat own = mirrored_labels(search) == id;
        if (cv::countNonZero(own) < 3) continue;
        rois.push_back({cv::boundingRect(own) + search.tl(), -1, -1});
        ids.push_back(id);
        roi_feature.push_back(j);
      }
      if (!rois.empty()) {
        auto d = RoiDisparity(mirrored_left, mirrored_right, mirrored_labels, rois, ids);
        if (!d.ok()) return d.error();
        for (size_t r = 0; r < rois.size(); ++r) {
          const cv::Rect& box = rois[r].rect;
          auto region = RobustRegionDisparity((*d)(box), mirrored_labels(box) == ids[r], options_.region_depth);
          if (!region.ok() || region->disparity_px < options_.disparity.min_disparity + 1.0 ||
              region->disparity_px > options_.disparity.max_disparity - 1.0) {
            continue;
          }
          right_dense[roi_feature[r]] = DenseGuess{region->disparity_px, region->sigma_px};
        }
      }
    }
    for (int j : right_open) {
      if (!right_patch[j]) continue;
      const FlowerDetection& f = right_detections.flowers[rf_of[j]];
      const GuidedMatch m = decide(*right_patch[j], right_dense[j], right_rect, left_rect, right_stamens, f.id,
                                   rf[j].centroid_px, 1.0);
      // Where a left stamen lies, that flower had its own chance: no second guess.
      if (m.status == MatchStatus::kMatched && OwnStamenAt(left_stamens, m.other_px, lf, lf_of, left_detections) == 0) {
        right_guided.push_back({j, m});
      }
    }
    // Uniqueness among the guided matches: two that land on one place (or one right flower)
    // are both left out.
    constexpr double kSamePlacePx = 6.0;
    std::vector<Eigen::Vector2d> guided_left;
    std::vector<Eigen::Vector2d> guided_right;
    std::vector<int> guided_landed;
    std::vector<std::pair<int, int>> guided_of;  // (0 = left-only k / 1 = right-only index)
    for (size_t k = 0; k < lf.size(); ++k) {
      if (!left_guided_ok[k]) continue;
      guided_left.push_back(lf[k].centroid_px);
      guided_right.push_back(left_guided[k].other_px);
      guided_landed.push_back(landed_feature[k]);
      guided_of.emplace_back(0, static_cast<int>(k));
    }
    for (size_t r = 0; r < right_guided.size(); ++r) {
      guided_left.push_back(right_guided[r].match.other_px);
      guided_right.push_back(rf[right_guided[r].feature].centroid_px);
      guided_landed.push_back(right_guided[r].feature);
      guided_of.emplace_back(1, static_cast<int>(r));
    }
    std::vector<std::string> rejected(guided_of.size());
    std::vector<MatchStatus> rejected_as(guided_of.size(), MatchStatus::kUnmatched);
    for (size_t a = 0; a < guided_of.size(); ++a) {
      for (size_t b = a + 1; b < guided_of.size(); ++b) {
        const bool same_right = (guided_right[a] - guided_right[b]).norm() < kSamePlacePx ||
                                (guided_landed[a] >= 0 && guided_landed[a] == guided_landed[b]);
        const bool same_left = (guided_left[a] - guided_left[b]).norm() < kSamePlacePx;
        if (!same_right && !same_left) continue;
        for (size_t c : {a, b}) {
          rejected[c] = "another flower's guided match lands on the same place";
          rejected_as[c] = MatchStatus::kAmbiguous;
        }
      }
    }
    // The disparity-gradient limit against every centroid or dense match.
    for (size_t a = 0; a < guided_of.size(); ++a) {
      if (!rejected[a].empty()) continue;
      for (size_t k = 0; k < lf.size(); ++k) {
        if (final_right[k] < 0) continue;
        const Eigen::Vector2d matched_right = lf[k].centroid_px - Eigen::Vector2d(final_disparity[k], 0.0);
        const double tau = DisparityGradient(guided_left[a], guided_right[a], lf[k].centroid_px, matched_right);
        if (tau > options_.matching.max_disparity_gradient) {
          rejected[a] = "its guided match breaks the disparity-gradient limit with flower #" +
                        std::to_string(left_detections.flowers[lf_of[k]].id);
          break;
        }
      }
    }
    for (size_t a = 0; a < guided_of.size(); ++a) {
      const auto [side, index] = guided_of[a];
      if (side == 0) {
        if (!rejected[a].empty()) {
          left_guided_ok[index] = false;
          left_guided[index].status = rejected_as[a];
          left_guided[index].reason = rejected[a];
        } else if (landed_feature[index] >= 0) {
          final_right[index] = landed_feature[index];
          final_disparity[index] = left_guided[index].disparity_px;
        }
      } else if (!rejected[a].empty()) {
        right_guided[index].match.status = rejected_as[a];
      }
    }
    for (const RightGuided& r : right_guided) {
      if (r.match.status != MatchStatus::kMatched) ++result.right_only_unlocated;
    }
    for (size_t j = 0; j < rf.size(); ++j) {
      const bool partnered = std::find(final_right.begin(), final_right.end(), static_cast<int>(j)) != final_right.end();
      const bool located_alone = std::any_of(right_guided.begin(), right_guided.end(), [&](const RightGuided& r) {
        return r.feature == static_cast<int>(j);
      });
      if (!partnered && !located_alone) ++result.right_only_unlocated;
    }
    for (size_t k = 0; k < lf.size(); ++k) {
      if (left_guided_ok[k]) method[k] = MatchMethod::kGuided;
    }
  }
  result.timings.disparity_ms = stage.ElapsedMs();

  stage.Restart();
  // Triangulates a matched flower into `out`: the pistil, its covariance and the growth axis
  // (the detector's monocular axis, turned into the left camera frame by axis_to_left, else
  // the ellipse). False (with the reason) when the disparity gives no point.
  auto locate_matched = [&](LocatedFlower& out, const Eigen::Vector2d& left_rectified,
                            const Eigen::Vector2d& right_rectified, double disparity, double sigma,
                            const FlowerDetection& f, const Eigen::Matrix3d& axis_to_left) {
    auto point = stereo_.RectifiedToLeft(left_rectified, disparity);
    if (!point.ok()) {
      out.reason = point.error().message;
      return false;
    }
    out.status = LocateStatus::kLocated;
    out.pistil_mm = *point;
    out.disparity_px = disparity;
    out.epipolar_error_px = left_rectified.y() - right_rectified.y();
    out.disparity_sigma_px = sigma;
    out.pistil_covariance_mm2 = CovarianceInLeft(stereo_, left_rectified, disparity, options_.pixel_sigma_px,
                                                 out.disparity_sigma_px, options_.baseline_sigma_mm);
    out.depth_sigma_mm = std::sqrt(out.pistil_covariance_mm2(2, 2));
    // No petal plane from two centroids: the detector's monocular axis, else the ellipse.
    const MonocularAxis mono = MonocularAxisOf(f, options_.detector.growth);
    const bool use_mono = options_.axis_mode != AxisMode::kStereo && mono.axis.allFinite();
    const Eigen::Vector3d axis = use_mono ? Eigen::Vector3d((axis_to_left * mono.axis).normalized())
                                          : EllipseGrowthAxis(stereo_, out.pistil_px, out.centre_px, f.tilt_deg);
    if (axis.allFinite()) {
      out.growth_axis = axis;
      out.axis_source = use_mono ? AxisSource::kMonocular : AxisSource::kEllipse;
      if (use_mono) out.axis_sigma_deg = mono.sigma_rad * 180.0 / kPi;
      out.tilt_deg = TiltDeg(out.pistil_mm, axis);
      const Eigen::Vector3d ray_b = stereo_.rect_from_left().transpose() *
                                    RectifiedRay(stereo_, stereo_.LeftToRectified(out.centre_px));
      out.centre_mm = NearestOnAxis(out.pistil_mm, axis, ray_b);
    }
    return true;
  };
  std::vector<int> feature_of(left_detections.flowers.size(), -1);
  for (size_t k = 0; k < lf_of.size(); ++k) feature_of[lf_of[k]] = static_cast<int>(k);
  for (size_t i = 0; i < left_detections.flowers.size(); ++i) {
    const FlowerDetection& f = left_detections.flowers[i];
    LocatedFlower out = FromDetection(f);
    out.status = LocateStatus::kUnmatched;
    const int k = feature_of[i];
    if (k < 0) {
      out.reason = "no stamen or pistil found to match";
      result.flowers.push_back(out);
      continue;
    }
    out.pistil_px = left_feature_px[i];
    const FeatureMatch& m = matches->left[k];
    const bool guided = left_guided_ok[k];
    if (final_right[k] < 0 && !guided) {
      out.status = (m.status == MatchStatus::kAmbiguous && !tie_lost[k]) || left_guided[k].status == MatchStatus::kAmbiguous
                       ? LocateStatus::kAmbiguous
                       : LocateStatus::kUnmatched;
      out.reason = tie_lost[k] ? "its candidates were taken by patch tie-breaks" : m.reason;
      if (!left_guided[k].reason.empty()) out.reason += "; guided search: " + left_guided[k].reason;
      result.flowers.push_back(out);
      continue;
    }
    const int j = final_right[k];
    const double disparity = guided ? left_guided[k].disparity_px : final_disparity[k];
    const Eigen::Vector2d right_rectified =
        guided ? left_guided[k].other_px : Eigen::Vector2d(rf[j].centroid_px);
    // Centroid and guided disparities carry both points' 2D error (sqrt(2) times one
    // point's); dense ones their region's.
    const double sigma = dense[k] ? dense_sigma[k] : std::sqrt(2.0) * options_.pixel_sigma_px;
    if (!locate_matched(out, lf[k].centroid_px, right_rectified, disparity, sigma, f, Eigen::Matrix3d::Identity())) {
      result.flowers.push_back(out);
      continue;
    }
    out.right_id = j >= 0 ? right_detections.flowers[rf_of[j]].id : left_guided_right_id[k];
    out.right_px = j >= 0 && !guided ? right_feature_px[rf_of[j]] : stereo_.RectifiedToRightPixel(right_rectified);
    out.dense_match = dense[k];
    out.match_method = method[k];
    out.detected_in = out.right_id >= 0 ? DetectedIn::kBoth : DetectedIn::kLeft;
    if (guided) out.match_score = left_guided[k].score;
    result.flowers.push_back(out);
    ++result.matched;
  }
  // The flowers only the right view's detector found, located by guided matching.
  int next_id = 0;
  for (const FlowerDetection& f : left_detections.flowers) next_id = std::max(next_id, f.id);
  for (const RightGuided& r : right_guided) {
    if (r.match.status != MatchStatus::kMatched) continue;
    const FlowerDetection& f = right_detections.flowers[rf_of[r.feature]];
    LocatedFlower out = FromDetection(f);
    out.id = ++next_id;
    const Eigen::Vector2d right_px = right_feature_px[rf_of[r.feature]];
    const Eigen::Matrix3d left_from_right = stereo_.rect_from_left().transpose() * stereo_.rect_from_right();
    const Eigen::Vector2d left_px = stereo_.RectifiedToLeftPixel(r.match.other_px);
    if (!left_px.allFinite()) continue;
    // The right view's outline and ellipse, carried over by the feature's shift.
    const Eigen::Vector2d shift = left_px - right_px;
    out.bbox += cv::Point(static_cast<int>(std::lround(shift.x())), static_cast<int>(std::lround(shift.y())));
    out.centre_px += shift;
    out.pistil_px = left_px;
    if (!locate_matched(out, r.match.other_px, rf[r.feature].centroid_px, r.match.disparity_px,
                       std::sqrt(2.0) * options_.pixel_sigma_px, f, left_from_right)) {
      continue;
    }
    out.right_id = f.id;
    out.right_px = right_px;
    out.match_method = MatchMethod::kGuided;
    out.detected_in = DetectedIn::kRight;
    out.match_score = r.match.score;
    result.flowers.push_back(out);
    ++result.matched;
  }
  result.timings.locate_ms = stage.ElapsedMs();
  result.timings.total_ms = total.ElapsedMs();
  (void)size;
  return result;
}
}  // namespace anthesis::vision
