// The simulated camera: renders the simulated world from a pose that can change between frames
// (set it directly, or give a provider that reads the gantry's current position). Each frame
// carries its camera_from_world pose; the ground truth of the last frame is kept for scoring.
#pragma once

#include <functional>
#include <mutex>
#include <optional>

#include "robot/camera_source.h"
#include "robot/sim/renderer.h"
#include "robot/sim/world.h"

namespace anthesis::robot {

struct SimulatedCameraOptions {
  double fps = 0.0;  // deliver at most this many frames per second (0 = as fast as rendered)
  sim::RenderOptions render;  // renderer settings (threads, supersampling)
  Status Validate() const;
};

class SimulatedCameraSource : public CameraSource {
 public:
  // Fails on an invalid camera, world or options.
  static Expected<std::unique_ptr<SimulatedCameraSource>> Create(
      sim::World world, const calibration::CameraModel& camera, const Rigid3& camera_from_world,
      const SimulatedCameraOptions& options = {});

  Expected<Frame> Next(std::chrono::milliseconds timeout) override;
  std::string Describe() const override;

  // Thread-safe: the pose of the next frame.
  void SetPose(const Rigid3& camera_from_world);
  // Thread-safe: ask `provider` for the pose at every frame (e.g. camera-from-world of the
  // gantry's current position); clears with an empty function.
  void SetPoseProvider(std::function<Rigid3()> provider);
  Rigid3 Pose() const;

  // Fault injection for tests of the consumers: the next `frames` calls wait their timeout and
  // return kTimeout, as a camera that stopped delivering does.
  void FailNextFrames(int frames);

  // Ground truth of the last delivered frame (empty before the first).
  std::optional<sim::ViewTruth> LastTruth() const;
  const sim::World& world() const { return scene_.world(); }

 private:
  SimulatedCameraSource(sim::PreparedScene scene, sim::SceneRenderer renderer, const Rigid3& pose,
                        const SimulatedCameraOptions& options);

  const sim::PreparedScene scene_;  // prepared once: the world does not change between frames
  const sim::SceneRenderer renderer_;
  const SimulatedCameraOptions options_;
  mutable std::mutex mutex_;  // guards the fields below
  Rigid3 pose_;
  std::function<Rigid3()> pose_provider_;
  int fail_frames_ = 0;
  std::optional<sim::ViewTruth> last_truth_;
  int64_t sequence_ = 0;
  TimestampUs next_due_us_ = 0;
};

}  // namespace anthesis::robot
