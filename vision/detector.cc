#include "vision/detector.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>

#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "vision/internal/detection_steps.h"
#include "vision/internal/staged_jobs.h"

namespace anthesis::vision {

namespace {

constexpr double kNoPistilConfidence = 0.5;
constexpr double kPi = 3.14159265358979323846;

cv::Point Rounded(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))};
}

// The largest stamen region whose centroid falls inside a flower (part) mask at roi.
const StamenRegion* StamenInside(const StamenResult& stamens, const cv::Mat& part_mask, const cv::Rect& roi) {
  for (const auto& s : stamens.regions) {  // largest first
    const cv::Point p = Rounded(s.centroid) - roi.tl();
    if (p.x < 0 || p.y < 0 || p.x >= part_mask.cols || p.y >= part_mask.rows) continue;
    if (part_mask.at<uint8_t>(p) != 0) return &s;
  }
  return nullptr;
}

// Seeds for splitting a fused region: its pistils or stamen discs (in ROI coordinates), and
// for stamen discs the disc's radius (px), which scales its flower's share of the region.
struct SplitSeedSet {
  std::vector<cv::Point2d> points;
  std::vector<double> radii;  // stamen discs' radii, or pistils' depths in the region; may be empty
};

// A region's centroid and radius sqrt(area / pi), in its ROI's coordinates.
struct RegionCentre {
  cv::Point2d centre;
  double radius = 0.0;
};

RegionCentre CentreOf(const cv::Mat& region_mask) {
  const cv::Moments r = cv::moments(region_mask, true);
  return {cv::Point2d(r.m10 / r.m00, r.m01 / r.m00), std::sqrt(cv::countNonZero(region_mask) / kPi)};
}

// Whether a pistil candidate's blob centroid lies within max_offset region radii of the region's
// centroid: FindPistilCandidates' max_offset_fraction test, computed the same way.
bool WithinOffset(const PistilResult& c, const RegionCentre& region, const cv::Rect& roi, double max_offset) {
  std::vector<cv::Point> contour = c.contour;
  for (auto& p : contour) p -= roi.tl();
  const cv::Moments m = cv::moments(contour);
  const cv::Point2d centre = m.m00 > 0.0 ? cv::Point2d(m.m10 / m.m00, m.m01 / m.m00)
                                         : cv::Point2d(cv::mean(contour)[0], cv::mean(contour)[1]);
  return !(cv::norm(centre - region.centre) > max_offset * region.radius);
}

// Cantaloupe pistil candidates of a region for SplitSeeds, searched once for both its calls
// (the round-pistil and the loose limits): out to the wider of the two offsets.
Expected<std::vector<PistilResult>> SeedCandidates(const cv::Mat& image_bgr, const FlowerRegion& region,
                                                   const cv::Mat& region_mask, const DetectorOptions& options) {
  PistilOptions pistil = options.pistil;
  if (options.split.loose_pistil_seeds) {
    pistil.max_offset_fraction = std::max(pistil.max_offset_fraction, options.split.loose_seed_offset_fraction);
  }
  return FindPistilCandidates(image_bgr, region_mask, region.bbox, pistil);
}

// candidates: SeedCandidates' (cantaloupe; unused with stamens). loose: cantaloupe pistil seeds
// by SplitOptions' loose limits instead of the round-pistil ones.
Expected<SplitSeedSet> SplitSeeds(const cv::Mat& image_bgr, const FlowerRegion& region, const cv::Mat& region_mask,
                                  const std::optional<StamenResult>& stamens, const DetectorOptions& options,
                                  const std::vector<PistilResult>& candidates, bool loose = false) {
  struct Seed {
    cv::Point2d point;  // ROI coordinates
    double area;
    double radius;
  };
  std::vector<Seed> seeds;
  if (stamens) {
    for (const auto& s : stamens->regions) {
      const cv::Point p = Rounded(s.centroid) - region.bbox.tl();
      if (p.x < 0 || p.y < 0 || p.x >= region_mask.cols || p.y >= region_mask.rows) continue;
      if (region_mask.at<uint8_t>(p) == 0) continue;
      // The disc's radius from its area, or half its bounding box's longer side (at most twice
      // that) when petals of a flower in front hide part of it.
      const double from_area = std::sqrt(s.area_px / kPi);
      const double from_box = 0.5 * std::max(s.bbox.width, s.bbox.height);
      seeds.push_back({s.centroid - cv::Point2d(region.bbox.tl()), double(s.area_px),
                       std::max(from_area, std::min(from_box, 2.0 * from_area))});
    }
  } else {
    const double max_offset = loose ? options.split.loose_seed_offset_fraction : options.pistil.max_offset_fraction;
    const double min_circularity = loose ? options.split.loose_seed_circularity : options.split.min_seed_circularity;
    const double min_contrast = loose ? options.split.loose_seed_contrast : 0.0;
    const RegionCentre whole = candidates.empty() ? RegionCentre{} : CentreOf(region_mask);
    for (const auto& c : candidates) {
      if (c.circularity >= min_circularity && c.contrast >= min_contrast &&
          WithinOffset(c, whole, region.bbox, max_offset)) {
        seeds.push_back({c.point - cv::Point2d(region.bbox.tl()), c.area_px, 0.0});
      }
    }
  }
  double largest = 0.0;
  for (const auto& s : seeds) largest = std::max(largest, s.area);
  std::sort(seeds.begin(), seeds.end(), [](const Seed& a, const Seed& b) { return a.area > b.area; });
  const double separation = options.split.min_seed_separation * std::sqrt(region.area_px / kPi);
  const bool by_disc = stamens && options.split.min_stamen_seed_separation > 0.0;
  const double min_ratio = stamens ? options.split.min_stamen_seed_area_ratio : options.split.min_seed_area_ratio;
  std::vector<Seed> kept;
  for (const auto& s : seeds) {
    if (s.area < min_ratio * largest) continue;
    bool near = false;
    for (const auto& k : kept) {
      const double limit = by_disc ? options.split.min_stamen_seed_separation * std::max(s.radius, k.radius) : separation;
      near = near || cv::norm(k.point - s.point) < limit;
    }
    if (!near) kept.push_back(s);
  }
  SplitSeedSet set;
  // Cantaloupe: a pistil's distance to the region's outline is about its flower's inner radius
  // (the side a neighbour covers is no outline), the size its share of the region scales with.
  const bool sized_pistils = !stamens && options.split.sized_pistil_flood && kept.size() >= 2;
  cv::Mat depth;
  if (sized_pistils) cv::distanceTransform(region_mask, depth, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  for (const auto& k : kept) {
    set.points.push_back(k.point);
    if (stamens && options.split.sized_stamen_flood) set.radii.push_back(k.radius);
    if (sized_pistils) {
      const cv::Point p = Rounded(k.point);
      const bool inside = p.x >= 0 && p.y >= 0 && p.x < depth.cols && p.y < depth.rows;
      set.radii.push_back(std::max(1.0, inside ? static_cast<double>(depth.at<float>(p)) : 0.0));
    }
  }
  return set;
}

// One flower of a split region: its region, its mask (cropped to region.bbox) and whether the
// colour split cut it (SplitOptions::colour_drop_pistilless).
struct FlowerPart {
  FlowerRegion region;
  cv::Mat mask;
  bool by_colour = false;
};

// The parts of a region whose ellipse fits it badly, cut by its seeds (SplitSeeds, else the
// distance peaks, else for cantaloupe the loose pistil seeds); empty when it stays whole.
// Cantaloupe parts are split again up to SplitOptions::max_split_depth levels (depth: this one's).
Expected<std::vector<FlowerPart>> SplitRegion(const cv::Mat& image_bgr, FlowerRegion& region, const cv::Mat& region_mask,
                                              double whole_iou, const std::optional<StamenResult>& stamens,
                                              const DetectorOptions& options, int depth) {
  std::vector<FlowerPart> flowers;
  const double max_iou = stamens ? options.split.max_stamen_ellipse_iou : options.split.max_ellipse_iou;
  const bool by_seeds = whole_iou < max_iou || max_iou >= 1.0;
  const bool by_colour = !stamens && options.split.colour_split && whole_iou < options.split.colour_max_ellipse_iou;
  if (!by_seeds && !by_colour) return flowers;
  const bool again = !stamens && depth + 1 < options.split.max_split_depth;
  std::vector<double> ious;  // the parts' ellipse IoUs, when a check or a next level needs them
  // The parts as flowers; checked: kept only when they are flower-shaped (loose seeds may be a
  // shadow on one flower, colour clusters a flower's own shading): their area-weighted ellipse
  // IoU at least the whole region's + min_gain.
  auto as_flowers = [&](const std::vector<cv::Mat>& parts, bool checked, double min_gain) {
    flowers.clear();
    ious.clear();
    for (const auto& part : parts) {
      FlowerRegion sub;
      if (cv::countNonZero(part) < options.regions.min_area_px) continue;
      if (!DescribeRegion(part, region.bbox.tl(), region.label, &sub)) continue;
      const cv::Rect local = sub.bbox - region.bbox.tl();
      cv::Mat sub_mask = part(local).clone();
      if (checked || again) {
        auto e = FitPetalEllipse(sub.contour, options.ellipse_points);
        ious.push_back(e.ok() ? EllipseRegionIoU(*e, sub_mask, sub.bbox) : 0.0);
      }
      flowers.push_back({std::move(sub), std::move(sub_mask)});
    }
    if (checked && !flowers.empty()) {
      double weighted = 0.0;
      double total_area = 0.0;
      for (size_t i = 0; i < flowers.size(); ++i) {
        weighted += ious[i] * flowers[i].region.area_px;
        total_area += flowers[i].region.area_px;
      }
      if (weighted < (whole_iou + min_gain) * total_area) {
        flowers.clear();
        ious.clear();
      }
    }
  };
  if (by_seeds) {
    std::vector<PistilResult> candidates;
    if (!stamens) {
      auto found = SeedCandidates(image_bgr, region, region_mask, options);
      if (!found.ok()) return found.error();
      candidates = std::move(*found);
    }
    auto seeds = SplitSeeds(image_bgr, region, region_mask, stamens, options, candidates);
    if (!seeds.ok()) return seeds.error();
    if (options.split.distance_peaks && seeds->points.size() < 2) {
      auto peaks = FindDistancePeaks(region_mask, options.split.peaks);
      if (peaks.size() >= 2) *seeds = SplitSeedSet{std::move(peaks), {}};
    }
    bool loose = false;
    if (!stamens && seeds->points.size() < 2 && options.split.loose_pistil_seeds) {
      seeds = SplitSeeds(image_bgr, region, region_mask, stamens, options, candidates, true);
      if (!seeds.ok()) return seeds.error();
      loose = true;
    }
    if (seeds->points.size() >= 2) {
      as_flowers(seeds->radii.empty() ? SplitBySeeds(region_mask, seeds->points)
                                      : SplitBySizedSeeds(region_mask, seeds->points, seeds->radii),
                 loose, options.split.loose_min_iou_gain);
    }
  }
  // Cantaloupe (session 9): no seeds, or the loose seeds' cut was not flower-shaped: the colours.
  if (flowers.empty() && by_colour) {
    const ColourSplit colour = SplitByColour(image_bgr, region_mask, region.bbox, options.split.colour);
    if (!colour.parts.empty()) as_flowers(colour.parts, true, options.split.colour_min_iou_gain);
    for (auto& f : flowers) f.by_colour = true;
  }
  if (!again) return flowers;
  std::vector<FlowerPart> out;
  for (size_t i = 0; i < flowers.size(); ++i) {
    auto parts_of_part = SplitRegion(image_bgr, flowers[i].region, flowers[i].mask, ious[i], stamens, options, depth + 1);
    if (!parts_of_part.ok()) return parts_of_part.error();
    if (parts_of_part->empty()) {
      out.push_back(std::move(flowers[i]));
    } else {
      for (auto& f : *parts_of_part) out.push_back(std::move(f));
    }
  }
  return out;
}

// Key points of one flower (a region, or a part of a split region).
// `fitted` is the region's ellipse and its IoU when already computed (the split check).
Expected<std::optional<FlowerDetection>> DescribeFlower(const cv::Mat& image_bgr, FlowerRegion& region,
                                                        const cv::Mat& region_mask,
                                                        const std::optional<StamenResult>& stamens,
                                                        const DetectorOptions& options,
                                                        const std::optional<std::pair<EllipseFit, double>>& fitted) {
  Expected<EllipseFit> ellipse = fitted ? Expected<EllipseFit>(fitted->first)
                                        : FitPetalEllipse(region.contour, options.ellipse_points);
  if (!ellipse.ok()) return std::optional<FlowerDetection>();  // a degenerate sliver, not a flower
  FlowerDetection flower;
  flower.bbox = region.bbox;
  flower.area_px = region.area_px;
  flower.ellipse = *ellipse;
  flower.tilt_deg = TiltDeg(flower.ellipse);
  flower.centre = flower.ellipse.centre;
  if (options.petal_tips >= 3 && options.species == Species::kCantaloupe) {
    if (auto tips = FindPetalTips(region.contour, flower.ellipse, options.petal_tips)) {
      flower.centre = tips->centre;
      flower.centre_from_tips = true;
    }
  }
  double keypoint_confidence = kNoPistilConfidence;
  const StamenRegion* stamen = stamens ? StamenInside(*stamens, region_mask, region.bbox) : nullptr;
  if (stamen != nullptr) {
    flower.stamen_centroid = stamen->centroid;
    flower.stamen_area_px = stamen->area_px;
    flower.stamen_bbox = stamen->bbox;
    flower.pistil = stamen->centroid;
    flower.pistil_found = true;
    keypoint_confidence = 1.0;
  } else {
    std::optional<PistilPrior> prior;
    if (flower.centre_from_tips && options.pistil_reach + options.pistil_reach_tilt > 0.0) {
      // The arrow grows with the tilt (|AB| = ring offset x sin(tilt)); the stigma's own
      // radius is the constant part.
      const double sin_tilt = std::sin(flower.tilt_deg * kPi / 180.0);
      prior = PistilPrior{flower.centre,
                          (options.pistil_reach + options.pistil_reach_tilt * sin_tilt) * flower.ellipse.semi_major_px};
    }
    // Cantaloupe (session 11): without the petal tips, the flower's centroid is a weaker guide.
    // Cantaloupe (session 11): a ragged blob's darkest part; without the petal tips, the
    // flower's centroid is a weaker guide.
    PistilOptions pistil_options = options.pistil;
    if (options.species == Species::kCantaloupe) {
      pistil_options.core_below_circularity = options.pistil_core_below_circularity;
    }
    PistilOptions untipped = pistil_options;
    if (options.species == Species::kCantaloupe) {
      untipped.closeness_width = options.untipped_pistil_closeness_width;
      untipped.contrast_power = options.untipped_pistil_contrast_power;
    }
    auto pistil = FindPistil(image_bgr, region_mask, region.bbox, prior ? pistil_options : untipped, prior);
    if (pistil.ok() && prior && !pistil->found) pistil = FindPistil(image_bgr, region_mask, region.bbox, pistil_options);
    if (!pistil.ok()) return pistil.error();
    if (pistil->found) {
      flower.pistil = pistil->point;
      flower.pistil_found = true;
      keypoint_confidence = pistil->circularity;
      // Cantaloupe (sessions 7-8): A on the stigma sphere's outline centre when the dark blob is
      // not round (a crescent, a cast shadow, the shaded throat) and a circle near it has a
      // clearly stronger outline (stigma_sphere.h).
      if (options.species == Species::kCantaloupe && pistil->circularity < options.stigma_sphere_below_circularity &&
          (prior || options.untipped_stigma_sphere)) {
        auto sphere = FindStigmaSphere(image_bgr, region_mask, region.bbox, flower.pistil,
                                       flower.ellipse.semi_major_px, options.stigma_sphere, prior);
        if (!sphere.ok()) return sphere.error();
        if (sphere->moved) flower.pistil = sphere->centre;
      }
    }
  }
  flower.orientation_deg = std::numeric_limits<double>::quiet_NaN();
  flower.paper_orientation_deg = std::numeric_limits<double>::quiet_NaN();
  if (flower.pistil_found) {
    flower.paper_orientation_deg = OrientationDeg(flower.pistil, flower.ellipse.centre);
    EllipseFit centred = flower.ellipse;
    centred.centre = flower.centre;
    const OrientationEstimate o = EstimateOrientation(flower.pistil, centred, options.orientation);
    flower.orientation_deg = o.orientation_deg;
    flower.orientation_sigma_deg = o.sigma_deg;
    if (options.growth_axis) {
      // The anchored outline model is tuned on cantaloupes (five broad petals round a stigma).
      GrowthAxisOptions growth = options.growth;
      if (options.species != Species::kCantaloupe) growth.anchored_above_asymmetry = std::numeric_limits<double>::infinity();
      flower.growth = EstimateGrowthAxis(region.contour, flower.pistil, flower.centre,
                                         options.camera ? &*options.camera : nullptr, growth);
      if (flower.growth.valid && std::isfinite(flower.growth.orientation_deg)) {
        flower.orientation_deg = flower.growth.orientation_deg;
        flower.orientation_sigma_deg = flower.growth.sigma_deg;
      }
    }
  } else {
    flower.pistil = flower.centre;
  }
  const double iou = fitted ? fitted->second : EllipseRegionIoU(flower.ellipse, region_mask, region.bbox);
  flower.score = iou * keypoint_confidence;
  flower.contour = std::move(region.contour);
  return std::optional<FlowerDetection>(std::move(flower));
}

}  // namespace

Status SplitOptions::Validate() const {
  const bool ok = std::isfinite(max_ellipse_iou) && max_ellipse_iou >= 0.0 && max_ellipse_iou <= 1.0 &&
                  std::isfinite(max_stamen_ellipse_iou) && max_stamen_ellipse_iou >= 0.0 &&
                  max_stamen_ellipse_iou <= 1.0 &&
                  std::isfinite(min_stamen_seed_separation) && min_stamen_seed_separation >= 0.0 &&
                  std::isfinite(min_seed_circularity) && min_seed_circularity >= 0.0 && min_seed_circularity <= 1.0 &&
                  std::isfinite(min_seed_area_ratio) && min_seed_area_ratio >= 0.0 && min_seed_area_ratio <= 1.0 &&
                  std::isfinite(min_stamen_seed_area_ratio) && min_stamen_seed_area_ratio >= 0.0 &&
                  min_stamen_seed_area_ratio <= 1.0 &&
                  std::isfinite(min_seed_separation) && min_seed_separation >= 0.0 &&
                  std::isfinite(peaks.min_peak_px) && peaks.min_peak_px >= 0.0 &&
                  std::isfinite(peaks.min_peak_ratio) && peaks.min_peak_ratio >= 0.0 && peaks.min_peak_ratio <= 1.0 &&
                  std::isfinite(peaks.min_rise_px) && peaks.min_rise_px >= 0.0 &&
                  std::isfinite(peaks.min_rise_fraction) && peaks.min_rise_fraction >= 0.0 &&
                  peaks.min_rise_fraction <= 1.0 &&
                  std::isfinite(loose_seed_circularity) && loose_seed_circularity >= 0.0 && loose_seed_circularity <= 1.0 &&
                  std::isfinite(loose_seed_contrast) && loose_seed_contrast >= 0.0 && loose_seed_contrast <= 1.0 &&
                  std::isfinite(loose_seed_offset_fraction) && loose_seed_offset_fraction > 0.0 &&
                  loose_seed_offset_fraction <= 10.0 &&
                  std::isfinite(loose_min_iou_gain) && loose_min_iou_gain >= -1.0 && loose_min_iou_gain <= 1.0 &&
                  max_split_depth >= 1 && max_split_depth <= 4 && std::isfinite(colour_min_iou_gain) &&
                  colour_min_iou_gain >= -1.0 && colour_min_iou_gain <= 1.0 && std::isfinite(colour_max_ellipse_iou) &&
                  colour_max_ellipse_iou >= 0.0 && colour_max_ellipse_iou <= 1.0;
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "split options out of range (IoU, circularity, contrast, area ratio, peak ratio and rise "
                     "fraction in [0, 1], separation, peak depth and rise >= 0, loose seed offset in (0, 10], "
                     "loose and colour IoU gain in [-1, 1], colour IoU limit in [0, 1], split depth 1-4)");
  }
  ANTHESIS_RETURN_IF_ERROR(colour.Validate());
  return Status::Ok();
}

Status DetectorOptions::Validate() const {
  ANTHESIS_RETURN_IF_ERROR(segmentation.Validate());
  ANTHESIS_RETURN_IF_ERROR(regions.Validate());
  ANTHESIS_RETURN_IF_ERROR(pistil.Validate());
  ANTHESIS_RETURN_IF_ERROR(stamen.Validate());
  ANTHESIS_RETURN_IF_ERROR(orientation.Validate());
  ANTHESIS_RETURN_IF_ERROR(split.Validate());
  ANTHESIS_RETURN_IF_ERROR(growth.Validate());
  ANTHESIS_RETURN_IF_ERROR(stigma_sphere.Validate());
  if (camera) ANTHESIS_RETURN_IF_ERROR(camera->Validate());
  if (!(std::isfinite(pistil_reach) && pistil_reach >= 0.0 && pistil_reach <= 2.0 &&
        std::isfinite(pistil_reach_tilt) && pistil_reach_tilt >= 0.0 && pistil_reach_tilt <= 2.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "pistil_reach and pistil_reach_tilt must be in [0, 2]");
  }
  if (!(std::isfinite(untipped_pistil_closeness_width) && untipped_pistil_closeness_width > 0.0 &&
        std::isfinite(untipped_pistil_contrast_power) && untipped_pistil_contrast_power >= 0.0 &&
        untipped_pistil_contrast_power <= 4.0 && std::isfinite(pistil_core_below_circularity) &&
        pistil_core_below_circularity >= 0.0 && pistil_core_below_circularity <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "untipped_pistil_closeness_width must be > 0, untipped_pistil_contrast_power in [0, 4] and "
                     "pistil_core_below_circularity in [0, 1]");
  }
  if (!(std::isfinite(stigma_sphere_below_circularity) && stigma_sphere_below_circularity >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "stigma_sphere_below_circularity must be finite and >= 0");
  }
  if (petal_tips != 0 && (petal_tips < 3 || petal_tips > 12)) {
    return MakeError(ErrorCode::kInvalidArgument, "petal_tips must be 0 or in [3, 12]");
  }
  return Status::Ok();
}

namespace internal {

Expected<DetectionStart> StartDetection(const cv::Mat& image_bgr, const DetectorOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (options.camera && !image_bgr.empty() &&
      (options.camera->width != image_bgr.cols || options.camera->height != image_bgr.rows)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "camera model is " + std::to_string(options.camera->width) + "x" +
                         std::to_string(options.camera->height) + " but the image is " +
                         std::to_string(image_bgr.cols) + "x" + std::to_string(image_bgr.rows));
  }
  DetectionStart start;
  DetectionResult& result = start.result;
  result.species = options.species;
  result.method = options.segmentation.method;
  auto segmentation = SegmentFlowers(image_bgr, options.species, options.segmentation);
  if (!segmentation.ok()) return segmentation.error();
  for (const auto& t : segmentation->timings) result.timings.push_back({"segment." + t.stage, t.ms});
  result.mask = segmentation->mask;

  try {
    Stopwatch watch;
    if (options.species == Species::kChrysanthemum) {
      auto found = FindStamens(image_bgr, result.mask, options.stamen);
      if (!found.ok()) return found.error();
      start.stamens = std::move(*found);
      result.stamen_mask = start.stamens->mask;
      // A yellow centre found outside the petal mask (FindStamens' outside reach) is part of
      // its flower: it and the ring of reach around it (the dark gap between a shaded centre
      // and its petals) join the petal pieces around it into one region, with the stamen inside.
      if (const int r = options.stamen.outside_reach_px; r > 0) {
        cv::Mat outside = start.stamens->mask & ~result.mask;
        if (cv::countNonZero(outside) > 0) {
          cv::dilate(outside, outside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
          result.mask = result.mask | outside;
        }
      }
      result.timings.push_back({"stamens", watch.ElapsedMs()});
      watch.Restart();
    }
    auto regions = ExtractFlowerRegions(result.mask, options.regions);
    if (!regions.ok()) return regions.error();
    start.regions = std::move(*regions);
    result.timings.push_back({"regions", watch.ElapsedMs()});
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("detection failed: ") + e.what());
  }
  return start;
}

Expected<std::vector<FlowerDetection>> DetectRegionFlowers(const cv::Mat& image_bgr, DetectionStart& start,
                                                           size_t index, const DetectorOptions& options) {
  std::vector<FlowerDetection> found;
  try {
    FlowerRegion& region = start.regions.regions[index];
    const std::optional<StamenResult>& stamens = start.stamens;
    const cv::Mat region_mask = RegionMask(start.regions, region.label, region.bbox);
    std::vector<FlowerPart> flowers;
    std::optional<std::pair<EllipseFit, double>> whole_fit;
    if (auto ellipse = FitPetalEllipse(region.contour, options.ellipse_points); ellipse.ok()) {
      whole_fit = std::make_pair(*ellipse, EllipseRegionIoU(*ellipse, region_mask, region.bbox));
    }
    if (options.split.enabled && whole_fit) {
      auto parts = SplitRegion(image_bgr, region, region_mask, whole_fit->second, stamens, options, 0);
      if (!parts.ok()) return parts.error();
      flowers = std::move(*parts);
    }
    const bool whole = flowers.empty();
    if (whole) flowers.push_back({std::move(region), region_mask});
    // Session 10: a colour-split part in which no pistil is found is a shaded petal or a
    // neighbour's rim, not a flower: dropped (when every part would be dropped, the region is
    // described whole).
    bool dropped = false;
    for (auto& part : flowers) {
      auto flower = DescribeFlower(image_bgr, part.region, part.mask, stamens, options,
                                   whole ? whole_fit : std::nullopt);
      if (!flower.ok()) return flower.error();
      if (!flower->has_value()) continue;
      if (options.split.colour_drop_pistilless && part.by_colour && !(*flower)->pistil_found) {
        dropped = true;
        continue;
      }
      found.push_back(std::move(**flower));
    }
    if (dropped && found.empty()) {
      auto flower = DescribeFlower(image_bgr, region, region_mask, stamens, options, whole_fit);
      if (!flower.ok()) return flower.error();
      if (flower->has_value()) found.push_back(std::move(**flower));
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("detection failed: ") + e.what());
  }
  return found;
}

DetectionResult FinishDetection(DetectionStart&& start, std::vector<std::vector<FlowerDetection>>&& per_region,
                                double keypoints_ms) {
  DetectionResult result = std::move(start.result);
  for (auto& flowers : per_region) {
    for (auto& f : flowers) result.flowers.push_back(std::move(f));
  }
  std::stable_sort(result.flowers.begin(), result.flowers.end(),
                   [](const FlowerDetection& a, const FlowerDetection& b) { return a.area_px > b.area_px; });
  for (size_t i = 0; i < result.flowers.size(); ++i) result.flowers[i].id = static_cast<int>(i + 1);
  result.timings.push_back({"keypoints", keypoints_ms});
  result.total_ms = start.total.ElapsedMs();
  return result;
}

double RegionWork(const DetectionStart& start, size_t index) {
  return static_cast<double>(start.regions.regions[index].bbox.area());
}

Expected<std::vector<DetectionResult>> DetectFlowersOnCores(const std::vector<cv::Mat>& images,
                                                            const std::vector<const DetectorOptions*>& options,
                                                            int threads,
                                                            const std::vector<std::function<void()>>& side_steps) {
  const size_t frames = images.size();
  if (options.size() != frames) return MakeError(ErrorCode::kInvalidArgument, "one detector options per frame");
  std::vector<std::optional<Expected<DetectionStart>>> starts(frames);
  std::vector<std::vector<size_t>> order(frames);  // each frame's regions, largest first
  std::vector<std::vector<std::optional<Expected<std::vector<FlowerDetection>>>>> found(frames);
  std::vector<double> started_regions_ms(frames, 0.0);  // when the frame's regions were known
  std::vector<std::function<int()>> steps;
  for (size_t f = 0; f < frames; ++f) {
    steps.push_back([&, f]() -> int {
      starts[f] = StartDetection(images[f], *options[f]);
      if (!starts[f]->ok()) return 0;
      const DetectionStart& start = **starts[f];
      const size_t n = start.regions.regions.size();
      order[f].resize(n);
      for (size_t i = 0; i < n; ++i) order[f][i] = i;
      std::stable_sort(order[f].begin(), order[f].end(),
                       [&](size_t a, size_t b) { return RegionWork(start, a) > RegionWork(start, b); });
      found[f].resize(n);
      started_regions_ms[f] = start.total.ElapsedMs();
      return static_cast<int>(n);
    });
  }
  for (const auto& side : side_steps) {
    steps.push_back([&side]() -> int {
      side();
      return 0;
    });
  }
  RunStagedJobs(threads, steps, [&](int list, int job) {
    const size_t f = static_cast<size_t>(list);
    const size_t i = order[f][static_cast<size_t>(job)];
    found[f][i] = DetectRegionFlowers(images[f], **starts[f], i, *options[f]);
  });
  std::vector<DetectionResult> results;
  for (size_t f = 0; f < frames; ++f) {
    if (!starts[f]->ok()) return starts[f]->error();
    std::vector<std::vector<FlowerDetection>> per_region(found[f].size());
    for (size_t i = 0; i < found[f].size(); ++i) {
      if (!found[f][i]->ok()) return found[f][i]->error();
      per_region[i] = std::move(**found[f][i]);
    }
    DetectionStart& start = **starts[f];
    const double keypoints_ms = start.total.ElapsedMs() - started_regions_ms[f];
    results.push_back(FinishDetection(std::move(start), std::move(per_region), keypoints_ms));
  }
  return results;
}

}  // namespace internal

Expected<DetectionResult> DetectFlowers(const cv::Mat& image_bgr, const DetectorOptions& options) {
  auto start = internal::StartDetection(image_bgr, options);
  if (!start.ok()) return start.error();
  Stopwatch watch;
  std::vector<std::vector<FlowerDetection>> per_region(start->regions.regions.size());
  for (size_t i = 0; i < per_region.size(); ++i) {
    auto flowers = internal::DetectRegionFlowers(image_bgr, *start, i, options);
    if (!flowers.ok()) return flowers.error();
    per_region[i] = std::move(*flowers);
  }
  return internal::FinishDetection(std::move(*start), std::move(per_region), watch.ElapsedMs());
}

}  // namespace anthesis::vision
