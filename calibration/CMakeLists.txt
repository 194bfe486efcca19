# calibration: the root module. Base types shared by every module (base/: errors, progress,
# timing; rigid transforms), the camera model, and the calibration engine.

set(CALIBRATION_BASE_SOURCES
  base/expected.cc
  camera_model.cc
)

# Calibration engine (issue 4): detection, view quality, coverage, solvers, stereo, rig, files.
set(CALIBRATION_ENGINE_SOURCES
  board_observation.cc
  calibration_job.cc
  calibration_report.cc
  calibration_session.cc
  camera_file.cc
  chessboard.cc
  coverage.cc
  internal/mono_bundle.cc
  mono_calibration.cc
  opencv_baseline.cc
  report_image.cc
  rig_calibration.cc
  stereo_calibration.cc
  synthetic_views.cc
  view_quality.cc
)

anthesis_add_library(NAME calibration
  SOURCES ${CALIBRATION_BASE_SOURCES} ${CALIBRATION_ENGINE_SOURCES}
  PUBLIC_DEPS opencv_core opencv_imgproc opencv_calib3d Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS Ceres::ceres yaml-cpp)
