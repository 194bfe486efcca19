#include "gui/app/frame_sources.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include "gui/app/stereo_board_source.h"
#include "robot/sim/chessboard_scene.h"
#include "robot/sim_camera_source.h"

namespace anthesis::gui {

bool IsSimulatedSpec(const std::string& spec) { return spec == "sim" || spec.rfind("sim:", 0) == 0; }

bool IsBoardSpec(const std::string& spec) { return spec == "board" || spec.rfind("board:", 0) == 0; }

bool IsRigBoardSpec(const std::string& spec) { return spec == "rigboard" || spec.rfind("rigboard:", 0) == 0; }

bool IsArmBoardSpec(const std::string& spec) { return spec == "armboard" || spec.rfind("armboard:", 0) == 0; }

bool IsStereoBoardSpec(const std::string& spec) { return spec == "stereoboard" || spec.rfind("stereoboard:", 0) == 0; }

std::string SimulatedCameraName(const std::string& spec) {
  if (IsStereoBoardSpec(spec)) return spec.size() > 12 ? spec.substr(12) : "";
  if (IsRigBoardSpec(spec) || IsArmBoardSpec(spec)) return spec.size() > 9 ? spec.substr(9) : "";
  if (IsBoardSpec(spec)) return spec.size() > 6 ? spec.substr(6) : "";
  return spec.size() > 4 ? spec.substr(4) : "";
}

bool FrameHasPose(const robot::Frame& frame) {
  return !frame.camera_from_world.rotation.isApprox(Eigen::Quaterniond::Identity()) ||
         frame.camera_from_world.translation.norm() > 1e-9;
}

bool FrameTakenAt(const robot::Frame& frame, const Eigen::Vector3d& expected_mm) {
  constexpr double kPoseMatchMm = 0.05;  // a simulated frame rendered at the pose
  return !FrameHasPose(frame) || (frame.camera_from_world.translation - expected_mm).norm() < kPoseMatchMm;
}

namespace {

const robot::CameraProfile* FindProfileCamera(const robot::RigProfile& profile, const std::string& name) {
  if (name.empty()) return profile.cameras.empty() ? nullptr : &profile.cameras[0];
  return profile.FindCamera(name);
}

Error UnknownCamera(const robot::RigProfile& profile, const std::string& name) {
  std::string known;
  for (const auto& c : profile.cameras) known += (known.empty() ? "" : ", ") + c.name;
  return MakeError(ErrorCode::kNotFound, "the rig has no camera '" + name + "' (" + known + ")");
}

constexpr int kBoardPoses = 48;

// The printed board the request asks for.
robot::sim::ChessboardSceneOptions BoardScene(const SimCameraRequest& sim) {
  robot::sim::ChessboardSceneOptions scene;
  scene.inner_cols = sim.board_cols;
  scene.inner_rows = sim.board_rows;
  scene.square_mm = sim.board_square_mm;
  return scene;
}

// The rig camera in front of a printed board, the board moved to a new pose every hold_s
// seconds as an operator does; poses vary distance, tilt, roll and place in the image.
Expected<std::unique_ptr<robot::CameraSource>> OpenBoardSource(const SimCameraRequest& sim,
                                                               const robot::CameraProfile& camera) {
  const robot::sim::ChessboardSceneOptions scene = BoardScene(sim);
  auto world = robot::sim::MakeChessboardWorld(scene, sim.seed);
  if (!world.ok()) return world.error();
  if (!world->chessboard) return MakeError(ErrorCode::kInternal, "the chessboard scene has no board");
  const calibration::CameraModel model = ProfileCameraModel(camera);
  robot::sim::ChessboardPoseOptions pose_options;
  std::vector<Rigid3> poses;
  for (int i = 0; i < kBoardPoses; ++i) {
    auto pose = robot::sim::SampleChessboardCameraPose(model, *world->chessboard, pose_options, sim.seed * 7919 + i);
    if (pose.ok()) poses.push_back(*pose);
  }
  if (poses.empty()) {
    return MakeError(ErrorCode::kFailedPrecondition, "the rig camera '" + camera.name + "' cannot see the whole board");
  }
  robot::SimulatedCameraOptions options;
  options.fps = sim.fps;
  options.render.threads = 1;
  auto source = robot::SimulatedCameraSource::Create(*world, model, poses.front(), options);
  if (!source.ok()) return source.error();
  const auto start = std::chrono::steady_clock::now();
  const double hold_s = std::max(0.2, sim.board_hold_s);
  (*source)->SetPoseProvider([poses, start, hold_s]() {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return poses[static_cast<size_t>(elapsed / hold_s) % poses.size()];
  });
  return std::unique_ptr<robot::CameraSource>(std::move(source).value());
}

// The rig camera looking at a board fixed to the rig, from wherever the gantry is.
Expected<std::unique_ptr<robot::CameraSource>> OpenRigBoardSource(const SimCameraRequest& sim,
                                                                  const robot::CameraProfile& camera,
                                                                  RigBoardTarget* placed) {
  const robot::sim::ChessboardSceneOptions scene = BoardScene(sim);
  auto world = robot::sim::MakeChessboardWorld(scene, sim.seed);
  if (!world.ok()) return world.error();
  calibration::ChessboardSpec board;
  board.cols = sim.board_cols;
  board.rows = sim.board_rows;
  board.square_mm = sim.board_square_mm;
  const AxisPositions start = sim.position ? sim.position->Get() : AxisPositions{};
  auto target = PlaceRigBoard(camera, start, board, scene.margin_mm);
  if (!target.ok()) return target.error();
  if (world->chessboard) target->origin_in_world = world->chessboard->CornersInWorld().front();
  robot::SimulatedCameraOptions options;
  options.fps = sim.fps;
  options.render.threads = 1;
  auto source = robot::SimulatedCameraSource::Create(*world, ProfileCameraModel(camera), target->CameraFromWorld(start), options);
  if (!source.ok()) return source.error();
  (*source)->SetPoseProvider([target = *target, position = sim.position]() {
    return target.CameraFromWorld(position ? position->Get() : AxisPositions{});
  });
  if (placed != nullptr) *placed = *target;
  return std::unique_ptr<robot::CameraSource>(std::move(source).value());
}

// The rig camera watching a board clamped on the arm's flange, from wherever the gantry and the
// arm are.
Expected<std::unique_ptr<robot::CameraSource>> OpenArmBoardSource(const SimCameraRequest& sim,
                                                                  const robot::CameraProfile& camera,
                                                                  ArmBoardTarget* placed) {
  const robot::sim::ChessboardSceneOptions scene = BoardScene(sim);
  auto world = robot::sim::MakeChessboardWorld(scene, sim.seed);
  if (!world.ok()) return world.error();
  if (!world->chessboard) return MakeError(ErrorCode::kInternal, "the chessboard scene has no board");
  auto target = ClampArmBoard(*sim.profile, camera, *world->chessboard);
  if (!target.ok()) return target.error();
  auto pose = [target = *target, position = sim.position, joints = sim.arm_joints]() {
    return target.CameraFromWorld(position ? position->Get() : AxisPositions{},
                                  JointsFromBoard(joints ? joints->Get() : AxisPositions{}));
  };
  robot::SimulatedCameraOptions options;
  options.fps = sim.fps;
  options.render.threads = 1;
  auto source = robot::SimulatedCameraSource::Create(*world, ProfileCameraModel(camera), pose(), options);
  if (!source.ok()) return source.error();
  (*source)->SetPoseProvider(pose);
  if (placed != nullptr) *placed = *target;
  return std::unique_ptr<robot::CameraSource>(std::move(source).value());
}

}  // namespace

Status CheckSourceSpec(const std::string& spec) {
  if (IsSimulatedSpec(spec) || IsBoardSpec(spec) || IsRigBoardSpec(spec) || IsArmBoardSpec(spec)) return Status::Ok();
  if (IsStereoBoardSpec(spec)) {
    auto names = ParseStereoCameraNames(SimulatedCameraName(spec));
    if (!names.ok()) return names.error();
    return Status::Ok();
  }
  auto parsed = robot::ParseCameraSourceSpec(spec);
  if (!parsed.ok()) return parsed.error();
  return parsed->Validate();
}

Expected<std::unique_ptr<robot::CameraSource>> OpenFrameSource(const std::string& spec,
                                                               const SimCameraRequest& sim,
                                                               SimWorld* world,
                                                               RigBoardTarget* placed,
                                                               ArmBoardTarget* arm_placed) {
  if (IsStereoBoardSpec(spec)) {
    if (!sim.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile for the simulated cameras");
    auto names = ParseStereoCameraNames(SimulatedCameraName(spec));
    if (!names.ok()) return names.error();
    StereoBoardRequest request;
    request.left = names->first;
    request.right = names->second;
    request.board_cols = sim.board_cols;
    request.board_rows = sim.board_rows;
    request.board_square_mm = sim.board_square_mm;
    request.hold_s = sim.board_hold_s;
    request.fps = sim.fps;
    request.seed = sim.seed;
    auto source = StereoBoardSource::Create(*sim.profile, request);
    if (!source.ok()) return source.error();
    return std::unique_ptr<robot::CameraSource>(std::move(source).value());
  }
  if (IsBoardSpec(spec) || IsRigBoardSpec(spec) || IsArmBoardSpec(spec)) {
    if (!sim.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile for the simulated camera");
    const robot::CameraProfile* camera = FindProfileCamera(*sim.profile, SimulatedCameraName(spec));
    if (camera == nullptr) return UnknownCamera(*sim.profile, SimulatedCameraName(spec));
    if (IsRigBoardSpec(spec)) return OpenRigBoardSource(sim, *camera, placed);
    if (IsArmBoardSpec(spec)) return OpenArmBoardSource(sim, *camera, arm_placed);
    return OpenBoardSource(sim, *camera);
  }
  if (!IsSimulatedSpec(spec)) {
    auto parsed = robot::ParseCameraSourceSpec(spec);
    if (!parsed.ok()) return parsed.error();
    return robot::OpenCameraSource(*parsed);
  }
  if (!sim.profile) return MakeError(ErrorCode::kFailedPrecondition, "no rig profile for the simulated camera");
  const std::string name = SimulatedCameraName(spec);
  const robot::CameraProfile* camera = FindProfileCamera(*sim.profile, name);
  if (camera == nullptr) return UnknownCamera(*sim.profile, name);
  const std::string key = sim.profile->name + "/" + (sim.profile->cameras.empty() ? "" : sim.profile->cameras[0].name) +
                          "/" + vision::SpeciesName(sim.species) + "/" + std::to_string(sim.seed);
  // One world per rig, species and seed, framed by the rig's first camera, so every camera of a
  // stereo rig sees the same plants.
  if (!world->world || world->key != key) {
    auto generated = GenerateSimWorld(*sim.profile, sim.profile->cameras[0], sim.species, sim.seed);
    if (!generated.ok()) return generated.error();
    *world = std::move(generated).value();
    world->key = key;
  }
  robot::SimulatedCameraOptions options;
  options.fps = sim.fps;
  options.render.threads = 1;  // the other core draws the UI and runs the detector
  const Rigid3 gantry_from_world = world->gantry_from_world;
  const robot::CameraProfile camera_profile = *camera;
  auto camera_from_world = [camera_profile, gantry_from_world, board = sim.position]() {
    const AxisPositions position = board ? board->Get() : AxisPositions{};
    return GantryFromCamera(camera_profile, position).Inverse() * gantry_from_world;
  };
  auto source = robot::SimulatedCameraSource::Create(*world->world, ProfileCameraModel(*camera), camera_from_world(),
                                                     options);
  if (!source.ok()) return source.error();
  (*source)->SetPoseProvider(camera_from_world);
  return std::unique_ptr<robot::CameraSource>(std::move(source).value());
}

}  // namespace anthesis::gui
