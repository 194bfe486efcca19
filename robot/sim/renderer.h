// The CPU scene renderer (headless, no GL): casts one ray per pixel through the camera's lens
// model (CameraModel::PixelRay, so the image carries the lens distortion), supersamples the
// pixels on object edges, shades with sun, sky and cast shadows, then applies the lens and sensor
// effects of the world's Imaging conditions. Any camera_from_world pose works.
// The output is deterministic: the same world, camera, pose and options give the same bytes, for
// any thread count.
//
// Ground truth per view (ViewTruth), conventions:
//   - pixels in OpenCV's convention (centre of the top-left pixel = (0, 0)), distorted image;
//   - pistil_px = A = projection of the 3D pistil point; centre_px = B = projection of the
//     petal-ring centre (see world.h: B lies on the growth axis, beyond A);
//   - orientation_deg = atan2(B.y - A.y, B.x - A.x) in degrees, image axes (x right, y down, so
//     positive angles turn clockwise on screen), in (-180, 180];
//   - tilt_deg = angle between the growth axis and the direction from the pistil to the camera
//     centre (0 = the flower faces the camera, 90 = seen edge-on);
//   - depth = z in the camera frame (mm) of the surface seen at the pixel centre.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"
#include "robot/sim/world.h"

namespace anthesis::robot::sim {

// Labels of the part mask (CV_8UC1).
enum class Part : uint8_t {
  kNothing = 0,     // sky (the ray hit nothing)
  kPetal = 1,       // flower petals (and the receptacle under a chrysanthemum head)
  kPistil = 2,      // cantaloupe stigma
  kStamen = 3,      // chrysanthemum stamen disc
  kLeaf = 4,
  kStem = 5,        // stems, petioles, pedicels, ovaries
  kGround = 6,
  kBackdrop = 7,
  kChessboard = 8,
  kStructure = 9,   // greenhouse frame
};

struct FlowerViewTruth {
  int id = 0;  // the flower's label in the instance mask
  vision::Species species = vision::Species::kCantaloupe;
  Eigen::Vector2d pistil_px = Eigen::Vector2d::Zero();  // A (may lie outside the image)
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // B
  double orientation_deg = 0.0;  // image angle of A -> B, see the file comment
  double arrow_length_px = 0.0;  // |B - A|; orientation is ill-defined when this is ~0
  double tilt_deg = 0.0;         // see the file comment
  // Pixel counts at pixel centres, inside the image: pixels where this flower is the nearest
  // surface (visible) and where its surface is hit at all, ignoring what is in front (unoccluded).
  int visible_pixels = 0;
  int unoccluded_pixels = 0;
  double visible_fraction = 0.0;  // visible / unoccluded (0 when the flower is out of view)
  bool pistil_in_image = false;   // A inside the image
  bool pistil_visible = false;    // the ray through A first hits this flower's pistil/stamen
  cv::Rect bbox;                  // of the visible pixels (empty when none)
  // Chrysanthemum: centroid of the visible stamen-disc pixels (paper H's feature point).
  int stamen_visible_pixels = 0;
  Eigen::Vector2d stamen_centroid_px = Eigen::Vector2d::Zero();
  // 3D truth (mm; axis unit vectors).
  Eigen::Vector3d pistil_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d ring_centre_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_in_world = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d pistil_in_camera = Eigen::Vector3d::Zero();
  Eigen::Vector3d ring_centre_in_camera = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_in_camera = Eigen::Vector3d::UnitZ();
  double petal_radius_mm = 0.0;
  double ring_offset_mm = 0.0;
};

struct ChessboardViewTruth {
  int inner_cols = 0;
  int inner_rows = 0;
  double square_mm = 0.0;
  Rigid3 camera_from_board;
  // Inner corners projected through the lens model, row by row (index j * inner_cols + i,
  // board point (i * square_mm, j * square_mm, 0)).
  std::vector<Eigen::Vector2d> corners_px;
  bool all_corners_in_image = false;
};

struct ViewTruth {
  calibration::CameraModel camera;
  Rigid3 camera_from_world;
  std::vector<FlowerViewTruth> flowers;  // every flower of the world, by id
  std::optional<ChessboardViewTruth> chessboard;
  LightPreset light = LightPreset::kDirect;
};

struct RenderedView {
  cv::Mat image;          // CV_8UC3 BGR
  cv::Mat instance_mask;  // CV_16UC1: 0 = not a flower, k = flower id (whole head with centre)
  cv::Mat part_mask;      // CV_8UC1: Part labels
  cv::Mat depth_mm;       // CV_32FC1: camera z in mm at each pixel centre, 0 where nothing is hit
  ViewTruth truth;
};

struct RenderOptions {
  // Supersampling of pixels on object edges: n x n samples (1 = none). Interiors get 1 sample.
  int edge_samples = 3;
  // Edge pixels of the chessboard get n x n samples, for corner accuracy in calibration tests.
  int chessboard_edge_samples = 6;
  bool sensor_effects = true;  // apply the world's noise, blur, vignetting, haze (else clean)
  int shadow_map_size = 512;   // texels along the longer side of the sun's shadow map (0 = no shadows)
  int threads = 0;             // worker threads; 0 = all cores. Results do not depend on it.
  Status Validate() const;
};

namespace internal {
struct RayTable;
struct PreparedData;
}  // namespace internal

// A world made ready for rendering: its primitives compiled and the sun's shadow map cast. All
// of this is independent of the camera pose, so a live camera that renders one world from many
// poses prepares it once (SceneRenderer::Prepare) and renders the prepared scene.
class PreparedScene {
 public:
  const World& world() const;

 private:
  friend class SceneRenderer;
  std::shared_ptr<const internal::PreparedData> data_;  // immutable, shared by copies
};

// Renders worlds through one camera model. Construction precomputes the lens rays of every
// pixel corner (about 0.1 s for 640x480), so keep one renderer per camera and reuse it.
class SceneRenderer {
 public:
  static Expected<SceneRenderer> Create(const calibration::CameraModel& camera,
                                        const RenderOptions& options = {});

  const calibration::CameraModel& camera() const { return camera_; }
  const RenderOptions& options() const { return options_; }

  // Renders `world` seen from `camera_from_world`. Fails on an invalid world or pose.
  Expected<RenderedView> Render(const World& world, const Rigid3& camera_from_world) const;

  // The pose-independent half of Render (copies the world). Fails on an invalid world.
  Expected<PreparedScene> Prepare(const World& world) const;
  // Same result as Render(scene.world(), camera_from_world), without redoing the preparation.
  Expected<RenderedView> Render(const PreparedScene& scene, const Rigid3& camera_from_world) const;

  // Ground truth alone (no image): projections and 3D poses; pixel counts stay 0 and
  // pistil_visible false. Cheap: for planning views.
  ViewTruth ProjectTruth(const World& world, const Rigid3& camera_from_world) const;

 private:
  SceneRenderer(const calibration::CameraModel& camera, const RenderOptions& options,
                std::shared_ptr<const internal::RayTable> rays);

  calibration::CameraModel camera_;
  RenderOptions options_;
  std::shared_ptr<const internal::RayTable> rays_;  // immutable, shared by copies
};

// One-off convenience: creates a renderer and renders one view.
Expected<RenderedView> RenderView(const World& world, const calibration::CameraModel& camera,
                                  const Rigid3& camera_from_world,
                                  const RenderOptions& options = {});

}  // namespace anthesis::robot::sim
