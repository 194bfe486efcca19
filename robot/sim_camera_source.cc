#include "robot/sim_camera_source.h"

#include <cmath>
#include <string>
#include <thread>

#include "robot/internal/frame_pacing.h"

namespace anthesis::robot {

Status SimulatedCameraOptions::Validate() const {
  if (!std::isfinite(fps) || fps < 0.0 || fps > 1000.0) {
    return MakeError(ErrorCode::kInvalidArgument, "simulated camera fps must be in [0, 1000]");
  }
  return render.Validate();
}

SimulatedCameraSource::SimulatedCameraSource(sim::PreparedScene scene, sim::SceneRenderer renderer,
                                             const Rigid3& pose,
                                             const SimulatedCameraOptions& options)
    : scene_(std::move(scene)), renderer_(std::move(renderer)), options_(options), pose_(pose) {}

Expected<std::unique_ptr<SimulatedCameraSource>> SimulatedCameraSource::Create(
    sim::World world, const calibration::CameraModel& camera, const Rigid3& camera_from_world,
    const SimulatedCameraOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  auto renderer = sim::SceneRenderer::Create(camera, options.render);
  if (!renderer.ok()) return renderer.error();
  auto scene = renderer->Prepare(world);
  if (!scene.ok()) return scene.error();
  return std::unique_ptr<SimulatedCameraSource>(new SimulatedCameraSource(
      std::move(scene).value(), std::move(renderer).value(), camera_from_world, options));
}

void SimulatedCameraSource::SetPose(const Rigid3& camera_from_world) {
  std::lock_guard<std::mutex> lock(mutex_);
  pose_ = camera_from_world;
}

void SimulatedCameraSource::SetPoseProvider(std::function<Rigid3()> provider) {
  std::lock_guard<std::mutex> lock(mutex_);
  pose_provider_ = std::move(provider);
}

Rigid3 SimulatedCameraSource::Pose() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pose_;
}

void SimulatedCameraSource::FailNextFrames(int frames) {
  std::lock_guard<std::mutex> lock(mutex_);
  fail_frames_ = std::max(0, frames);
}

std::optional<sim::ViewTruth> SimulatedCameraSource::LastTruth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_truth_;
}

Expected<Frame> SimulatedCameraSource::Next(std::chrono::milliseconds timeout) {
  std::function<Rigid3()> provider;
  Rigid3 pose;
  TimestampUs due = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (fail_frames_ > 0) {
      --fail_frames_;
      std::this_thread::sleep_for(timeout);
      return MakeError(ErrorCode::kTimeout, "simulated camera: no frame within " +
                                                std::to_string(timeout.count()) + " ms (injected fault)");
    }
    provider = pose_provider_;
    pose = pose_;
    due = next_due_us_;
  }
  // The provider may take a while (it may ask the gantry): call it outside the lock.
  if (provider) pose = provider();
  if (!internal::PaceFrame(options_.fps, &due, timeout)) {
    return MakeError(ErrorCode::kTimeout, "simulated camera: next frame not due within " +
                                              std::to_string(timeout.count()) + " ms");
  }
  auto view = renderer_.Render(scene_, pose);
  if (!view.ok()) return view.error();
  Frame frame;
  frame.image = view->image;
  frame.timestamp_us = NowUs();
  frame.camera_from_world = pose;
  std::lock_guard<std::mutex> lock(mutex_);
  pose_ = pose;
  next_due_us_ = due;
  frame.sequence = ++sequence_;
  last_truth_ = std::move(view->truth);
  return frame;
}

std::string SimulatedCameraSource::Describe() const {
  const calibration::CameraModel& c = renderer_.camera();
  return "simulated camera (" + std::to_string(c.width) + "x" + std::to_string(c.height) + ", " +
         std::to_string(world().flowers.size()) + " flowers, " +
         std::string(vision::SpeciesName(world().species)) + ")";
}

}  // namespace anthesis::robot
