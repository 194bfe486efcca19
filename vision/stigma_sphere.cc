#include "vision/stigma_sphere.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vision/image_checks.h"
#include "vision/internal/pistil_inputs.h"

namespace anthesis::vision {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

Status StigmaSphereOptions::Validate() const {
  const bool ok = std::isfinite(min_radius_fraction) && min_radius_fraction > 0.0 &&
                  std::isfinite(max_radius_fraction) && max_radius_fraction >= min_radius_fraction &&
                  max_radius_fraction <= 1.0 && std::isfinite(reach_fraction) && reach_fraction > 0.0 &&
                  reach_fraction <= 2.0 && std::isfinite(blur_sigma_px) && blur_sigma_px >= 0.0 &&
                  blur_sigma_px <= 10.0 && rays >= 8 && rays <= 360 && candidates >= 1 && candidates <= 100 && std::isfinite(min_gain) && min_gain >= 1.0 &&
                  std::isfinite(min_move_px) && min_move_px >= 0.0 && std::isfinite(toward_centre_gain) &&
                  toward_centre_gain >= 1.0 && std::isfinite(toward_centre_fraction) && toward_centre_fraction >= 0.0 &&
                  toward_centre_fraction <= 1.0;
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "stigma sphere options out of range (0 < min radius <= max radius <= 1, reach in (0, 2], "
                     "blur 0..10 px, 8..360 rays, 1..100 candidates, gains >= 1, move >= 0, toward-centre fraction "
                     "in [0, 1])");
  }
  return Status::Ok();
}

namespace {

// Edge score of circles on a gradient image: the mean of the weaker half of the |radial
// derivative| samples around the circle (an outline must go most of the way round).
class CircleEdgeScorer {
 public:
  CircleEdgeScorer(const cv::Mat& gx, const cv::Mat& gy, int rays) : gx_(gx), gy_(gy) {
    for (int k = 0; k < rays; ++k) {
      const double th = 2.0 * kPi * k / rays;
      dirs_.emplace_back(std::cos(th), std::sin(th));
    }
    samples_.resize(dirs_.size());
  }

  double Score(const cv::Point2d& c, double r) {
    for (size_t k = 0; k < dirs_.size(); ++k) {
      const cv::Point2d p = c + dirs_[k] * r;
      samples_[k] = std::abs(Sample(gx_, p) * dirs_[k].x + Sample(gy_, p) * dirs_[k].y);
    }
    const size_t half = samples_.size() / 2;
    std::nth_element(samples_.begin(), samples_.begin() + half, samples_.end());
    double sum = 0.0;
    for (size_t k = 0; k < half; ++k) sum += samples_[k];
    return sum / static_cast<double>(half);
  }

 private:
  static double Sample(const cv::Mat& m, const cv::Point2d& p) {
    if (!(p.x >= 0.0 && p.y >= 0.0 && p.x <= m.cols - 1.001 && p.y <= m.rows - 1.001)) return 0.0;
    const int ix = static_cast<int>(p.x);
    const int iy = static_cast<int>(p.y);
    const double fx = p.x - ix;
    const double fy = p.y - iy;
    const float* r0 = m.ptr<float>(iy);
    const float* r1 = m.ptr<float>(iy + 1);
    return (1 - fy) * ((1 - fx) * r0[ix] + fx * r0[ix + 1]) + fy * ((1 - fx) * r1[ix] + fx * r1[ix + 1]);
  }

  const cv::Mat& gx_;
  const cv::Mat& gy_;
  std::vector<cv::Point2d> dirs_;
  std::vector<double> samples_;
};

}  // namespace

Expected<StigmaSphere> FindStigmaSphere(const cv::Mat& image_bgr, const cv::Mat& region_mask, const cv::Rect& roi,
                                        const cv::Point2d& start, double semi_major_px,
                                        const StigmaSphereOptions& options,
                                        const std::optional<PistilPrior>& prior) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(internal::CheckPistilSearchInputs(image_bgr, region_mask, roi, prior));
  StigmaSphere out;
  out.centre = start;
  if (!(std::isfinite(semi_major_px) && semi_major_px > 0.0) || !std::isfinite(start.x) || !std::isfinite(start.y)) {
    return out;
  }
  try {
    const double r_min = std::max(1.5, options.min_radius_fraction * semi_major_px);
    const double r_max = std::max(r_min, options.max_radius_fraction * semi_major_px);
    const double reach = options.reach_fraction * semi_major_px;
    // The image patch the circles can touch, and its gradient.
    const int margin = static_cast<int>(std::ceil(reach + r_max)) + 3;
    const cv::Rect patch = cv::Rect(static_cast<int>(std::floor(start.x)) - margin,
                                    static_cast<int>(std::floor(start.y)) - margin, 2 * margin + 1, 2 * margin + 1) &
                           cv::Rect(0, 0, image_bgr.cols, image_bgr.rows);
    if (patch.width < 4 || patch.height < 4) return out;
    cv::Mat grey;
    cv::cvtColor(image_bgr(patch), grey, cv::COLOR_BGR2GRAY);
    cv::Mat grey_f;
    grey.convertTo(grey_f, CV_32F);
    if (options.blur_sigma_px > 0.0) cv::GaussianBlur(grey_f, grey_f, cv::Size(), options.blur_sigma_px);
    cv::Mat gx, gy;
    cv::Sobel(grey_f, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
    cv::Sobel(grey_f, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
    CircleEdgeScorer scorer(gx, gy, options.rays);
    const cv::Point2d origin(patch.tl());
    auto best_radius = [&](const cv::Point2d& c, double r_lo, double r_hi, double step, double* radius) {
      double best = -1.0;
      for (double r = r_lo; r <= r_hi + 1e-9; r += step) {
        const double sc = scorer.Score(c - origin, r);
        if (sc > best) {
          best = sc;
          *radius = r;
        }
      }
      return best;
    };
    auto inside = [&](const cv::Point2d& c) {
      const cv::Point p(static_cast<int>(std::lround(c.x)) - roi.x, static_cast<int>(std::lround(c.y)) - roi.y);
      if (prior && cv::norm(c - prior->centre) > prior->radius_px) return false;
      return p.x >= 0 && p.y >= 0 && p.x < region_mask.cols && p.y < region_mask.rows && region_mask.at<uint8_t>(p) != 0;
    };
    double start_radius = r_min;
    out.start_score = best_radius(start, r_min, r_max, 0.5, &start_radius);
    out.score = out.start_score;
    out.radius_px = start_radius;
    // Candidates by a circular Hough vote (each gradient pixel votes with its magnitude for
    // the centres r px along and against its gradient, radii in 1 px bins), normalised by the
    // circumference; the best few are scored by the robust edge score and refined (0.5 px).
    struct Candidate {
      double score;
      cv::Point2d centre;
      double radius;
    };
    constexpr float kMinVoteGradient = 1.0f;  // grey levels per px: flat petal pixels do not vote
    const int half = static_cast<int>(std::ceil(reach));
    const int side = 2 * half + 1;
    const int bins = std::max(1, static_cast<int>(std::floor(r_max - r_min)) + 1);
    const cv::Point base(static_cast<int>(std::lround(start.x)) - half, static_cast<int>(std::lround(start.y)) - half);
    std::vector<float> votes(static_cast<size_t>(bins * side * side), 0.f);
    for (int y = 1; y < gx.rows - 1; ++y) {
      const float* px = gx.ptr<float>(y);
      const float* py = gy.ptr<float>(y);
      for (int x = 1; x < gx.cols - 1; ++x) {
        const float m = std::sqrt(px[x] * px[x] + py[x] * py[x]);
        if (m < kMinVoteGradient) continue;
        const double ux = px[x] / m;
        const double uy = py[x] / m;
        const double ix = x + origin.x - base.x;
        const double iy = y + origin.y - base.y;
        for (int b = 0; b < bins; ++b) {
          const double r = r_min + b;
          for (const double sign : {-1.0, 1.0}) {
            const int cx = cvRound(ix + sign * r * ux);
            const int cy = cvRound(iy + sign * r * uy);
            if (cx < 0 || cy < 0 || cx >= side || cy >= side) continue;
            votes[static_cast<size_t>((b * side + cy) * side + cx)] += m;
          }
        }
      }
    }
    // Which centres may hold the sphere (the same for every radius bin).
    std::vector<uint8_t> allowed(static_cast<size_t>(side * side), 0);
    for (int cy = 1; cy < side - 1; ++cy) {
      for (int cx = 1; cx < side - 1; ++cx) {
        const cv::Point2d c(base.x + cx, base.y + cy);
        allowed[static_cast<size_t>(cy * side + cx)] = cv::norm(c - start) <= reach && inside(c) ? 1 : 0;
      }
    }
    std::vector<Candidate> voted;
    for (int b = 0; b < bins; ++b) {
      const double r = r_min + b;
      for (int cy = 1; cy < side - 1; ++cy) {
        for (int cx = 1; cx < side - 1; ++cx) {
          if (allowed[static_cast<size_t>(cy * side + cx)] == 0) continue;
          // 3x3 sum: the vote of a centre between bins.
          double v = 0.0;
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) v += votes[static_cast<size_t>((b * side + cy + dy) * side + cx + dx)];
          }
          voted.push_back({v / (2.0 * kPi * r), cv::Point2d(base.x + cx, base.y + cy), r});
        }
      }
    }
    const size_t top = std::min<size_t>(voted.size(), 16 * static_cast<size_t>(options.candidates));
    std::partial_sort(voted.begin(), voted.begin() + top, voted.end(),
                      [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    voted.resize(top);
    // The strongest few distinct centres, scored robustly.
    std::vector<Candidate> coarse;
    for (const auto& v : voted) {
      if (coarse.size() >= static_cast<size_t>(options.candidates)) break;
      bool near = false;
      for (const auto& c : coarse) near = near || cv::norm(c.centre - v.centre) < 2.0;
      if (near) continue;
      double radius = v.radius;
      const double sc = best_radius(v.centre, std::max(r_min, v.radius - 1.0), std::min(r_max, v.radius + 1.0), 0.5,
                                    &radius);
      coarse.push_back({sc, v.centre, radius});
    }
    const size_t keep = std::min<size_t>(2, coarse.size());
    std::partial_sort(coarse.begin(), coarse.begin() + keep, coarse.end(),
                      [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    Candidate best{-1.0, start, start_radius};
    for (size_t n = 0; n < keep; ++n) {
      for (double dy = -1.0; dy <= 1.0 + 1e-9; dy += 0.5) {
        for (double dx = -1.0; dx <= 1.0 + 1e-9; dx += 0.5) {
          const cv::Point2d c = coarse[n].centre + cv::Point2d(dx, dy);
          if (cv::norm(c - start) > reach || !inside(c)) continue;
          double radius = coarse[n].radius;
          const double sc = best_radius(c, std::max(r_min, coarse[n].radius - 0.5),
                                        std::min(r_max, coarse[n].radius + 0.5), 0.5, &radius);
          if (sc > best.score) best = {sc, c, radius};
        }
      }
    }
    const bool at_end = best.radius <= r_min + 0.25 || best.radius >= r_max - 0.25;
    // Towards the ring centre B: the sphere rather than the shadow it casts beside itself.
    const bool toward_centre =
        prior && cv::norm(best.centre - prior->centre) <
                     cv::norm(start - prior->centre) - options.toward_centre_fraction * semi_major_px;
    const double gain = toward_centre ? std::min(options.min_gain, options.toward_centre_gain) : options.min_gain;
    if (best.score > 0.0 && !at_end && best.score >= gain * out.start_score &&
        cv::norm(best.centre - start) >= options.min_move_px) {
      out.moved = true;
      out.centre = best.centre;
      out.radius_px = best.radius;
      out.score = best.score;
    }
    return out;
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("stigma sphere search failed: ") + e.what());
  }
}

}  // namespace anthesis::vision
