#include "calibration/synthetic_views.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

namespace anthesis::calibration {

namespace {

constexpr double kDegToRad = M_PI / 180.0;

bool AllInside(const CameraModel& camera, const std::vector<Eigen::Vector2d>& pixels, double margin) {
  for (const Eigen::Vector2d& p : pixels) {
    if (!p.allFinite() || !camera.InImage(p, margin)) return false;
  }
  return true;
}

BoardObservation NoisyObservation(const SyntheticView& view, const ChessboardSpec& board, cv::Size size,
                                  double noise_px, std::mt19937_64& rng, const std::string& name) {
  BoardObservation obs;
  obs.name = name;
  obs.image_size = size;
  obs.board_points = board.BoardPoints();
  std::normal_distribution<double> noise(0.0, noise_px > 0 ? noise_px : 1.0);
  obs.corners_px = view.true_corners_px;
  for (Eigen::Vector2d& p : obs.corners_px) {
    if (noise_px > 0) p += Eigen::Vector2d(noise(rng), noise(rng));
  }
  return obs;
}

}  // namespace

Status SyntheticViewOptions::Validate() const {
  if (view_count < 1 || view_count > 10000) return MakeError(ErrorCode::kInvalidArgument, "view count must be 1..10000");
  if (!(corner_noise_px >= 0) || !(outlier_px >= 0)) {
    return MakeError(ErrorCode::kInvalidArgument, "noise and outlier sizes must be >= 0");
  }
  if (!(max_tilt_deg >= 0 && max_tilt_deg < 80) || !(max_roll_deg >= 0 && max_roll_deg <= 180)) {
    return MakeError(ErrorCode::kInvalidArgument, "tilt must be 0..80 degrees and roll 0..180");
  }
  if (!(min_fill > 0 && min_fill <= max_fill && max_fill <= 1.5)) {
    return MakeError(ErrorCode::kInvalidArgument, "fill range must satisfy 0 < min <= max <= 1.5");
  }
  if (!(outlier_fraction >= 0 && outlier_fraction < 1)) {
    return MakeError(ErrorCode::kInvalidArgument, "outlier fraction must be in [0, 1)");
  }
  return Status::Ok();
}

Expected<std::vector<SyntheticView>> MakeSyntheticViews(const CameraModel& camera, const ChessboardSpec& board,
                                                        const SyntheticViewOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::vector<Eigen::Vector3d> points = board.BoardPoints();
  const Eigen::Vector3d board_centre((board.cols - 1) * 0.5 * board.square_mm, (board.rows - 1) * 0.5 * board.square_mm, 0.0);
  const double board_diagonal = board.square_mm * std::hypot(board.cols + 1.0, board.rows + 1.0);
  const double image_diagonal = std::hypot(camera.width, camera.height);

  // A jittered grid of target cells visited in random order, so views cover the image.
  const int grid_x = std::max(1, static_cast<int>(std::ceil(std::sqrt(options.view_count * 4.0 / 3.0))));
  const int grid_y = std::max(1, (options.view_count + grid_x - 1) / grid_x);
  std::vector<int> cells(static_cast<size_t>(grid_x * grid_y));
  std::iota(cells.begin(), cells.end(), 0);
  std::shuffle(cells.begin(), cells.end(), rng);

  std::vector<SyntheticView> views;
  for (int i = 0; i < options.view_count; ++i) {
    const int cell = cells[static_cast<size_t>(i) % cells.size()];
    bool placed = false;
    for (int attempt = 0; attempt < 400 && !placed; ++attempt) {
      const double relax = attempt < 200 ? 1.0 : 0.5;  // shrink tilt and size when a cell is hard
      const double fill = options.min_fill + (options.max_fill - options.min_fill) * unit(rng) * relax;
      // Compound tilts whose signs cycle through the four quadrants, so every tilt direction
      // is sampled: that is what pins down the focal length and the principal point.
      const double sign_x = (i % 4 == 0 || i % 4 == 1) ? 1.0 : -1.0;
      const double sign_y = (i % 4 == 0 || i % 4 == 2) ? 1.0 : -1.0;
      const double tilt_x = sign_x * options.max_tilt_deg * relax * (0.35 + 0.65 * unit(rng)) * kDegToRad;
      const double tilt_y = sign_y * options.max_tilt_deg * relax * (0.35 + 0.65 * unit(rng)) * kDegToRad;
      const double roll = options.max_roll_deg * (2.0 * unit(rng) - 1.0) * kDegToRad;
      // The cell picks where the board centre goes within the range that keeps a board of
      // this size inside the image, so big boards still reach the image corners.
      const double cx = ((cell % grid_x) + 0.15 + 0.7 * unit(rng)) / grid_x;
      const double cy = ((cell / grid_x) + 0.15 + 0.7 * unit(rng)) / grid_y;
      const double half_w = 0.45 * fill * image_diagonal * (board.cols + 1) / std::hypot(board.cols + 1.0, board.rows + 1.0);
      const double half_h = 0.45 * fill * image_diagonal * (board.rows + 1) / std::hypot(board.cols + 1.0, board.rows + 1.0);
      const double lo_x = std::min(options.margin_px + half_w, 0.5 * camera.width);
      const double lo_y = std::min(options.margin_px + half_h, 0.5 * camera.height);
      const Eigen::Vector2d target(lo_x + cx * (camera.width - 2 * lo_x) - 0.5, lo_y + cy * (camera.height - 2 * lo_y) - 0.5);
      const double distance = std::sqrt(camera.fx * camera.fy) * board_diagonal / (fill * image_diagonal);
      const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) *
                                        Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
                                        Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()))
                                           .toRotationMatrix();
      const Eigen::Vector3d ray = camera.PixelRay(target);
      if (!ray.allFinite() || ray.z() <= 0.05) continue;
      const Eigen::Vector3d centre_in_camera = ray * (distance / ray.z());
      SyntheticView view;
      view.camera_from_board = Rigid3(rotation, centre_in_camera - rotation * board_centre);
      view.true_corners_px.reserve(points.size());
      for (const Eigen::Vector3d& p : points) view.true_corners_px.push_back(camera.Project(view.camera_from_board * p));
      if (!AllInside(camera, view.true_corners_px, options.margin_px)) continue;
      views.push_back(std::move(view));
      placed = true;
    }
    if (!placed) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "cannot place synthetic board views inside the image; use a smaller board or fill");
    }
  }

  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI);
  for (size_t v = 0; v < views.size(); ++v) {
    SyntheticView& view = views[v];
    view.observation = NoisyObservation(view, board, cv::Size(camera.width, camera.height), options.corner_noise_px,
                                        rng, "synthetic " + std::to_string(v + 1));
    view.is_outlier.assign(points.size(), 0);
    for (size_t c = 0; c < points.size(); ++c) {
      if (unit(rng) < options.outlier_fraction) {
        const double a = angle(rng);
        view.observation.corners_px[c] += options.outlier_px * Eigen::Vector2d(std::cos(a), std::sin(a));
        view.is_outlier[c] = 1;
      }
    }
  }
  return views;
}

std::vector<BoardObservation> ResampleNoise(const std::vector<SyntheticView>& views, double noise_px, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px > 0 ? noise_px : 1.0);
  std::vector<BoardObservation> out;
  for (const SyntheticView& view : views) {
    BoardObservation obs = view.observation;
    for (size_t c = 0; c < obs.corners_px.size(); ++c) {
      obs.corners_px[c] = view.true_corners_px[c];
      if (noise_px > 0) obs.corners_px[c] += Eigen::Vector2d(noise(rng), noise(rng));
    }
    out.push_back(std::move(obs));
  }
  return out;
}

Expected<std::vector<StereoPair>> MakeSyntheticStereoPairs(const CameraModel& left, const CameraModel& right,
                                                           const Rigid3& right_from_left, const ChessboardSpec& board,
                                                           const SyntheticViewOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(right.Validate());
  auto views = MakeSyntheticViews(left, board, options);
  if (!views.ok()) return views.error();
  std::mt19937_64 rng(options.seed + 1000003);
  std::normal_distribution<double> noise(0.0, options.corner_noise_px > 0 ? options.corner_noise_px : 1.0);
  const std::vector<Eigen::Vector3d> points = board.BoardPoints();
  std::vector<StereoPair> pairs;
  for (size_t i = 0; i < views->size(); ++i) {
    const SyntheticView& v = (*views)[i];
    StereoPair pair;
    pair.name = "pair " + std::to_string(i + 1);
    pair.left = v.observation;
    BoardObservation obs;
    obs.name = pair.name + " right";
    obs.image_size = cv::Size(right.width, right.height);
    obs.board_points = points;
    bool inside = true;
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d px = right.Project(right_from_left * (v.camera_from_board * p));
      inside = inside && px.allFinite() && right.InImage(px, 2.0);
      if (options.corner_noise_px > 0) px += Eigen::Vector2d(noise(rng), noise(rng));
      obs.corners_px.push_back(px);
    }
    if (inside) pair.right = std::move(obs);
    pairs.push_back(std::move(pair));
  }
  return pairs;
}

Expected<cv::Mat> RenderBoardImage(const CameraModel& camera, const ChessboardSpec& board,
                                   const Rigid3& camera_from_board, const BoardRenderOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  if (options.supersampling < 1 || options.supersampling > 8) {
    return MakeError(ErrorCode::kInvalidArgument, "supersampling must be 1..8");
  }
  const int w = camera.width;
  const int h = camera.height;
  // Undistorted normalised coordinates at every pixel centre (with a one-pixel border); the
  // supersamples interpolate them bilinearly, which is exact to ~1e-6 px for real lenses.
  cv::Mat rays(h + 2, w + 2, CV_64FC2);
  cv::parallel_for_(cv::Range(0, h + 2), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      auto* row = rays.ptr<cv::Vec2d>(r);
      for (int c = 0; c < w + 2; ++c) {
        const Eigen::Vector2d n = camera.Undistort({(c - 1 - camera.cx) / camera.fx, (r - 1 - camera.cy) / camera.fy});
        row[c] = {n.x(), n.y()};
      }
    }
  });

  const Eigen::Matrix3d rotation = camera_from_board.RotationMatrix();
  const Eigen::Vector3d normal = rotation.col(2);
  const Eigen::Vector3d t = camera_from_board.translation;
  const double plane_d = normal.dot(t);
  const double s = board.square_mm;
  const double x_lo = -s * (1.0 + options.margin_squares);
  const double x_hi = s * (board.cols + options.margin_squares);
  const double y_lo = -s * (1.0 + options.margin_squares);
  const double y_hi = s * (board.rows + options.margin_squares);
  const int n = options.supersampling;

  cv::Mat image(h, w, CV_32F);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      float* out = image.ptr<float>(r);
      for (int c = 0; c < w; ++c) {
        double sum = 0.0;
        for (int sy = 0; sy < n; ++sy) {
          const double fy = (sy + 0.5) / n - 0.5;  // offset from the pixel centre
          const int r0 = fy < 0 ? r : r + 1;       // rays row index of the centre above
          const double wy = fy < 0 ? 1.0 + fy : fy;
          for (int sx = 0; sx < n; ++sx) {
            const double fx = (sx + 0.5) / n - 0.5;
            const int c0 = fx < 0 ? c : c + 1;
            const double wx = fx < 0 ? 1.0 + fx : fx;
            const cv::Vec2d a = rays.at<cv::Vec2d>(r0, c0);
            const cv::Vec2d b = rays.at<cv::Vec2d>(r0, c0 + 1);
            const cv::Vec2d cc = rays.at<cv::Vec2d>(r0 + 1, c0);
            const cv::Vec2d d = rays.at<cv::Vec2d>(r0 + 1, c0 + 1);
            const cv::Vec2d ray2 = (1 - wy) * ((1 - wx) * a + wx * b) + wy * ((1 - wx) * cc + wx * d);
            const Eigen::Vector3d ray(ray2[0], ray2[1], 1.0);
            const double denom = normal.dot(ray);
            double value = options.background;
            if (std::abs(denom) > 1e-12) {
              const double lambda = plane_d / denom;
              if (lambda > 0) {
                const Eigen::Vector3d on_board = rotation.transpose() * (lambda * ray - t);
                const double x = on_board.x();
                const double y = on_board.y();
                if (x >= x_lo && x <= x_hi && y >= y_lo && y <= y_hi) {
                  value = options.bright;
                  if (x >= -s && x <= s * board.cols && y >= -s && y <= s * board.rows) {
                    const long i = static_cast<long>(std::floor(x / s));
                    const long j = static_cast<long>(std::floor(y / s));
                    if (((i + j) & 1) == 0) value = options.dark;
                  }
                }
              }
            }
            sum += value;
          }
        }
        out[c] = static_cast<float>(sum / (n * n));
      }
    }
  });
  if (options.blur_sigma_px > 0) cv::GaussianBlur(image, image, cv::Size(), options.blur_sigma_px);
  if (options.noise_sigma > 0) {
    cv::Mat noise(h, w, CV_32F);
    cv::RNG rng(options.seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options.noise_sigma);
    image += noise;
  }
  cv::Mat out;
  image.convertTo(out, CV_8U);
  return out;
}

}  // namespace anthesis::calibration
