# vision: algorithms on images (cv::Mat in, result structs out), no file or device I/O.

# Shared input checks.
set(VISION_COMMON_SOURCES
  image_checks.cc
)

# 2D flower vision (issue 2): segmentation, FCM, key points, ellipse, orientation, detector.
set(VISION_2D_SOURCES
  colour_split.cc
  detection_matching.cc
  detector.cc
  fcm.cc
  flower_regions.cc
  grey_transform.cc
  growth_axis.cc
  internal/components.cc
  keypoints.cc
  mask_cleanup.cc
  overlay.cc
  segmentation.cc
  segmentation_metrics.cc
  stamen.cc
  stigma_sphere.cc
  thresholds.cc
)

# Depth and 3D (issue 3): census/SGM disparity, feature matching, triangulation, flower pose.
set(VISION_STEREO_SOURCES
  binocular_locator.cc
  census.cc
  disparity.cc
  disparity_metrics.cc
  disparity_visual.cc
  flower_locator.cc
  guided_matching.cc
  region_depth.cc
  stereo_matching.cc
  stereo_rectification.cc
  triangulation.cc
  two_view_locator.cc
  internal/locator_common.cc
  internal/sgm.cc
  internal/stereo_kernels.cc
)
# GCC 12's AVX-512 intrinsics (ours, and Eigen's in -O2 sanitizer builds) trip a false
# -Wmaybe-uninitialized (GCC bug 105593, fixed in 13).
set_source_files_properties(internal/sgm.cc internal/stereo_kernels.cc stereo_rectification.cc flower_locator.cc
  two_view_locator.cc binocular_locator.cc internal/locator_common.cc PROPERTIES
  COMPILE_OPTIONS "-Wno-maybe-uninitialized")

anthesis_add_library(NAME vision
  SOURCES ${VISION_COMMON_SOURCES} ${VISION_2D_SOURCES} ${VISION_STEREO_SOURCES}
  PUBLIC_DEPS anthesis::calibration opencv_core opencv_imgproc)
