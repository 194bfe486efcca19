#include "vision/stereo_matching.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace anthesis::vision {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

Status FeatureMatchOptions::Validate() const {
  auto bad = [](const std::string& m) -> Status { return MakeError(ErrorCode::kInvalidArgument, m); };
  if (!(epipolar_tolerance_px >= 0.0)) return bad("epipolar tolerance must be >= 0 px");
  if (!(min_disparity_px >= 0.0 && max_disparity_px > min_disparity_px)) {
    return bad("disparity range must satisfy 0 <= min < max");
  }
  if (!(max_disparity_gradient > 0.0)) return bad("disparity-gradient limit must be > 0");
  if (!(max_area_ratio == 0.0 || max_area_ratio >= 1.0)) return bad("area ratio limit must be 0 (off) or >= 1");
  if (!(part_hidden_row_fraction >= 0.0 && part_hidden_row_fraction <= 2.0)) {
    return bad("part-hidden row fraction must be in [0, 2]");
  }
  if (max_exhaustive_features < 1 || max_exhaustive_features > 10) {
    return bad("max exhaustive features must be in 1..10");
  }
  return Status::Ok();
}

double DisparityGradient(const Eigen::Vector2d& a_left, const Eigen::Vector2d& a_right, const Eigen::Vector2d& b_left,
                         const Eigen::Vector2d& b_right) {
  const double dxl = a_left.x() - b_left.x();
  const double dxr = a_right.x() - b_right.x();
  const double dy = 0.5 * ((a_left.y() + a_right.y()) - (b_left.y() + b_right.y()));
  const double parallax = std::abs(dxl - dxr);
  const double separation = std::sqrt(0.25 * (dxl + dxr) * (dxl + dxr) + dy * dy);
  if (separation < 1e-12) return parallax < 1e-12 ? 0.0 : std::numeric_limits<double>::infinity();
  return parallax / separation;
}

const char* MatchStatusName(MatchStatus status) {
  switch (status) {
    case MatchStatus::kMatched: return "matched";
    case MatchStatus::kUnmatched: return "unmatched";
    case MatchStatus::kAmbiguous: return "ambiguous";
  }
  return "unmatched";
}

namespace {

// The part-hidden rule (FeatureMatchOptions::part_hidden_row_fraction): centroids within that
// share of the larger radius of each other across the line, and the top or the bottom edges on
// one line.
bool PartHiddenOnLine(const StereoFeature& a, const StereoFeature& b, const FeatureMatchOptions& options) {
  if (options.part_hidden_row_fraction <= 0.0 || !(a.area_px > 0.0 && b.area_px > 0.0)) return false;
  const double radius = std::sqrt(std::max(a.area_px, b.area_px) / kPi);
  if (std::abs(a.centroid_px.y() - b.centroid_px.y()) > options.part_hidden_row_fraction * radius) return false;
  const double tolerance = options.epipolar_tolerance_px;
  return std::abs(a.top_px - b.top_px) <= tolerance || std::abs(a.bottom_px - b.bottom_px) <= tolerance;
}

struct Pair {
  int l;
  int r;
};

// Scores of a one-to-one assignment of a group: more pairs first, then fewer pairs breaking
// the disparity-gradient limit with each other.
struct Score {
  int size = 0;
  int violations = 0;
  bool Better(const Score& o) const { return size != o.size ? size > o.size : violations < o.violations; }
  bool Same(const Score& o) const { return size == o.size && violations == o.violations; }
};

class GroupSolver {
 public:
  GroupSolver(const std::vector<int>& lefts, const std::vector<std::vector<int>>& candidates,
              const std::vector<StereoFeature>& left, const std::vector<StereoFeature>& right, double gradient_limit)
      : lefts_(lefts), candidates_(candidates), left_(left), right_(right), limit_(gradient_limit) {}

  // All assignments with the best score (each as right index per group member, -1 = none).
  std::vector<std::vector<int>> Best() {
    current_.assign(lefts_.size(), -1);
    Search(0, 0, 0);
    return best_;
  }

 private:
  bool Violates(int li, int ri, int lj, int rj) const {
    return DisparityGradient(left_[li].centroid_px, right_[ri].centroid_px, left_[lj].centroid_px,
                             right_[rj].centroid_px) > limit_;
  }

  void Search(size_t k, int size, int violations) {
    // No way to reach the best size from here (ties are kept, so only strictly worse goes).
    if (!best_.empty() && size + static_cast<int>(lefts_.size() - k) < best_score_.size) return;
    if (k == lefts_.size()) {
      const Score s{size, violations};
      if (best_.empty() || s.Better(best_score_)) {
        best_.clear();
        best_score_ = s;
      }
      if (best_.empty() || s.Same(best_score_)) best_.push_back(current_);
      return;
    }
    // This left feature stays unmatched...
    Search(k + 1, size, violations);
    // ...or takes a free candidate.
    for (int r : candidates_[lefts_[k]]) {
      if (used_.count(r) != 0) continue;
      int added = 0;
      for (size_t j = 0; j < k; ++j) {
        if (current_[j] >= 0 && Violates(lefts_[k], r, lefts_[j], current_[j])) ++added;
      }
      used_.insert(r);
      current_[k] = r;
      Search(k + 1, size + 1, violations + added);
      current_[k] = -1;
      used_.erase(r);
    }
  }

  const std::vector<int>& lefts_;
  const std::vector<std::vector<int>>& candidates_;
  const std::vector<StereoFeature>& left_;
  const std::vector<StereoFeature>& right_;
  double limit_;
  std::vector<int> current_;
  std::set<int> used_;
  Score best_score_;
  std::vector<std::vector<int>> best_;
};

}  // namespace

Expected<FeatureMatchResult> MatchStereoFeatures(const std::vector<StereoFeature>& left,
                                                 const std::vector<StereoFeature>& right,
                                                 const FeatureMatchOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  for (const auto* set : {&left, &right}) {
    for (const StereoFeature& f : *set) {
      if (!f.centroid_px.allFinite() || !std::isfinite(f.area_px) || f.area_px < 0.0 || std::isinf(f.top_px) ||
          std::isinf(f.bottom_px)) {
        return MakeError(ErrorCode::kInvalidArgument,
                         "feature centroids and areas must be finite (areas >= 0), edge rows finite or NaN");
      }
    }
  }
  FeatureMatchResult result;
  result.left.resize(left.size());
  result.right_match.assign(right.size(), -1);

  // Epipolar, disparity range and size checks give each left feature its candidates.
  std::vector<std::vector<int>> candidates(left.size());
  std::vector<std::vector<int>> right_candidates(right.size());
  for (size_t i = 0; i < left.size(); ++i) {
    for (size_t j = 0; j < right.size(); ++j) {
      const double dy = left[i].centroid_px.y() - right[j].centroid_px.y();
      const double d = left[i].centroid_px.x() - right[j].centroid_px.x();
      if (std::abs(dy) > options.epipolar_tolerance_px && !PartHiddenOnLine(left[i], right[j], options)) continue;
      if (d < options.min_disparity_px || d > options.max_disparity_px) continue;
      if (options.max_area_ratio > 0.0 && left[i].area_px > 0.0 && right[j].area_px > 0.0) {
        const double ratio = std::max(left[i].area_px, right[j].area_px) / std::min(left[i].area_px, right[j].area_px);
        if (ratio > options.max_area_ratio) continue;
      }
      candidates[i].push_back(static_cast<int>(j));
      right_candidates[j].push_back(static_cast<int>(i));
    }
    result.left[i].candidates = candidates[i];
  }

  // Groups of competing features: connected parts of the candidate graph.
  std::vector<int> group(left.size(), -1);
  int groups = 0;
  for (size_t start = 0; start < left.size(); ++start) {
    if (group[start] >= 0 || candidates[start].empty()) continue;
    std::vector<int> stack = {static_cast<int>(start)};
    group[start] = groups;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (int j : candidates[i]) {
        for (int k : right_candidates[j]) {
          if (group[k] < 0) {
            group[k] = groups;
            stack.push_back(k);
          }
        }
      }
    }
    ++groups;
  }

  auto accept = [&](int i, int j) {
    FeatureMatch& m = result.left[i];
    m.status = MatchStatus::kMatched;
    m.right = j;
    m.disparity_px = left[i].centroid_px.x() - right[j].centroid_px.x();
    m.epipolar_error_px = left[i].centroid_px.y() - right[j].centroid_px.y();
    m.reason.clear();
    result.right_match[j] = i;
  };

  for (int g = 0; g < groups; ++g) {
    std::vector<int> members;
    for (size_t i = 0; i < left.size(); ++i) {
      if (group[i] == g) members.push_back(static_cast<int>(i));
    }
    if (static_cast<int>(members.size()) > options.max_exhaustive_features) {
      // Too many to try every assignment: keep pairs that are each other's only candidate.
      for (int i : members) {
        const auto& c = candidates[i];
        if (c.size() == 1 && right_candidates[c[0]].size() == 1) {
          accept(i, c[0]);
        } else {
          result.left[i].status = MatchStatus::kAmbiguous;
          result.left[i].reason = "too many competing features to resolve";
        }
      }
      continue;
    }
    GroupSolver solver(members, candidates, left, right, options.max_disparity_gradient);
    const std::vector<std::vector<int>> best = solver.Best();
    for (size_t k = 0; k < members.size(); ++k) {
      const int i = members[k];
      std::set<int> choices;
      for (const auto& assignment : best) choices.insert(assignment[k]);
      if (choices.size() == 1 && *choices.begin() >= 0) {
        accept(i, *choices.begin());
      } else if (choices.size() == 1) {
        result.left[i].status = MatchStatus::kUnmatched;
        result.left[i].reason = "its candidates are taken by better matches";
      } else {
        result.left[i].status = MatchStatus::kAmbiguous;
        result.left[i].reason = std::to_string(choices.size()) + " equally consistent assignments";
        result.left[i].tie = true;
      }
    }
  }
  for (size_t i = 0; i < left.size(); ++i) {
    FeatureMatch& m = result.left[i];
    if (m.status == MatchStatus::kUnmatched && m.reason.empty()) {
      m.reason = "no right feature on its epipolar line within the disparity range";
    }
    if (m.status == MatchStatus::kMatched) ++result.matched;
    if (m.status == MatchStatus::kUnmatched) ++result.unmatched;
    if (m.status == MatchStatus::kAmbiguous) ++result.ambiguous;
  }
  return result;
}

}  // namespace anthesis::vision
