#include "robot/sim/chessboard_scene.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "robot/sim/internal/scene_conditions.h"
#include "robot/sim/internal/sim_math.h"

namespace anthesis::robot::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

Error Invalid(const std::string& what) { return MakeError(ErrorCode::kInvalidArgument, what); }

}  // namespace

Status ChessboardSceneOptions::Validate() const {
  ChessboardTarget board;
  board.inner_cols = inner_cols;
  board.inner_rows = inner_rows;
  board.square_mm = square_mm;
  board.margin_mm = margin_mm;
  return board.Validate();
}

Status ChessboardPoseOptions::Validate() const {
  if (!std::isfinite(min_fill) || !std::isfinite(max_fill) || min_fill <= 0 || max_fill > 3 ||
      min_fill > max_fill) {
    return Invalid("chessboard fill range needs 0 < min <= max <= 3");
  }
  if (!std::isfinite(max_tilt_deg) || max_tilt_deg < 0 || max_tilt_deg > 80) {
    return Invalid("chessboard max tilt must be in [0, 80] degrees");
  }
  if (!std::isfinite(max_roll_deg) || max_roll_deg < 0 || max_roll_deg > 180) {
    return Invalid("chessboard max roll must be in [0, 180] degrees");
  }
  if (!std::isfinite(margin_px) || margin_px < 0) return Invalid("chessboard margin must be >= 0");
  if (max_attempts < 1) return Invalid("chessboard pose sampling needs at least one attempt");
  return Status::Ok();
}

Expected<World> MakeChessboardWorld(const ChessboardSceneOptions& options, uint64_t seed) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  internal::SceneRng rng(seed);
  World world;
  world.seed = seed;
  ChessboardTarget board;
  board.inner_cols = options.inner_cols;
  board.inner_rows = options.inner_rows;
  board.square_mm = options.square_mm;
  board.margin_mm = options.margin_mm;
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitZ();
  r.col(2) = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d centre = board.CentreInBoard();
  board.world_from_board = Rigid3(r, Eigen::Vector3d(0, 0, 400) - r * centre);
  world.chessboard = board;

  const bool lab = options.light == LightPreset::kLab;
  world.lighting = internal::DrawLighting(options.light, Eigen::Vector3d::UnitY(), rng);
  internal::ImagingDraw draw;
  draw.sensor_noise = options.sensor_noise;
  draw.blur = options.blur;
  draw.max_defocus_px = 0.8;
  draw.max_motion_blur_px = 0.0;
  draw.focus_min_mm = 300.0;
  draw.focus_max_mm = 700.0;
  world.imaging = internal::DrawImaging(world.lighting.preset, draw, rng);
  world.imaging.lens_blur_px = 0.6;
  if (options.sensor_noise) {
    // A calibration camera is set up with care: mild noise.
    world.imaging.read_noise_dn = std::min(world.imaging.read_noise_dn, 1.5);
    world.imaging.shot_noise = std::min(world.imaging.shot_noise, 0.012);
  }

  world.ground.kind = lab ? GroundKind::kLabFloor : GroundKind::kSoil;
  world.ground.color = lab ? Rgb{0.22f, 0.22f, 0.21f} : Rgb{0.1f, 0.065f, 0.038f};
  world.ground.texture_seed = rng.Next();
  Backdrop wall;
  wall.kind = lab ? BackdropKind::kLabWall : BackdropKind::kFoliage;
  wall.centre_in_world = Eigen::Vector3d(0, 600, 1500);
  wall.normal_in_world = -Eigen::Vector3d::UnitY();
  wall.up_in_world = Eigen::Vector3d::UnitZ();
  wall.half_width_mm = 6000.0;
  wall.half_height_mm = 2000.0;
  wall.color = lab ? internal::HsvToLinear(rng.Uniform(20, 50), rng.Uniform(0.05, 0.2),
                                           rng.Uniform(0.55, 0.75))
                   : internal::HsvToLinear(95, 0.65, 0.38);
  wall.texture_seed = rng.Next();
  world.backdrop = wall;
  // The board stands on a post.
  Stem post;
  post.kind = StemKind::kStructure;
  post.start_in_world = Eigen::Vector3d(0, 25, 0);
  post.end_in_world = Eigen::Vector3d(0, 25, 380);
  post.radius_mm = 12.0;
  post.color = {0.3f, 0.3f, 0.32f};
  world.stems.push_back(post);
  world.framing_camera_from_world =
      LookAt(Eigen::Vector3d(0, -600, 400), Eigen::Vector3d(0, 0, 400), Eigen::Vector3d::UnitZ());
  ANTHESIS_RETURN_IF_ERROR(world.Validate());
  return world;
}

Expected<Rigid3> SampleChessboardCameraPose(const calibration::CameraModel& camera,
                                            const ChessboardTarget& board,
                                            const ChessboardPoseOptions& options, uint64_t seed) {
  ANTHESIS_RETURN_IF_ERROR(camera.Validate());
  ANTHESIS_RETURN_IF_ERROR(board.Validate());
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  internal::SceneRng rng(seed ^ 0xB0A4Dull);
  const Eigen::Matrix3d r = board.world_from_board.RotationMatrix();
  const Eigen::Vector3d normal = r.col(2);      // the camera looks along +normal
  const Eigen::Vector3d board_up = -r.col(1);   // image up = board -y
  const Eigen::Vector3d centre = board.world_from_board * board.CentreInBoard();
  const double printed_width = (board.inner_cols + 1) * board.square_mm;
  const double printed_height = (board.inner_rows + 1) * board.square_mm;
  const std::vector<Eigen::Vector3d> corners = board.CornersInWorld();
  for (int attempt = 0; attempt < options.max_attempts; ++attempt) {
    const double fill = rng.Uniform(options.min_fill, options.max_fill);
    const double distance = camera.fx * printed_width / (fill * camera.width);
    const double tilt = options.max_tilt_deg * std::sqrt(rng.Unit()) * kDeg;
    const Eigen::Vector3d view = internal::TiltedDirection(normal, tilt, rng.Uniform(0, 2 * M_PI));
    const Eigen::Vector3d aim = centre + r.col(0) * rng.Uniform(-0.35, 0.35) * printed_width +
                                r.col(1) * rng.Uniform(-0.35, 0.35) * printed_height;
    const Eigen::Vector3d eye = aim - view * distance;
    const double roll = rng.Uniform(-options.max_roll_deg, options.max_roll_deg) * kDeg;
    const Eigen::Vector3d up = Eigen::AngleAxisd(roll, view) * board_up;
    const Rigid3 camera_from_world = LookAt(eye, aim, up);
    bool all_inside = true;
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d pc = camera_from_world * c;
      const Eigen::Vector2d px = camera.Project(pc);
      if (!(pc.z() > 0) || !px.allFinite() || !camera.InImage(px, options.margin_px)) {
        all_inside = false;
        break;
      }
    }
    if (all_inside) return camera_from_world;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "no camera pose sees the whole chessboard within " +
                       std::to_string(options.max_attempts) +
                       " attempts: lower the fill or the tilt, or use a smaller board");
}

}  // namespace anthesis::robot::sim
