# Vision tests: tests/vision/<file>_test.cc mirrors vision/<file>.h.

# 2D vision (issue 2): executable vision_2d_tests.
anthesis_add_test(NAME vision_2d_tests
  SOURCES
    detection_matching_test.cc
    detector_test.cc
    fcm_test.cc
    growth_axis_test.cc
    keypoints_test.cc
    mask_cleanup_test.cc
    segmentation_test.cc
    stamen_test.cc
    stigma_sphere_test.cc
    thresholds_test.cc
  DEPS anthesis::vision opencv_imgcodecs)

# 2D vision on rendered scenes with ground truth (robot/sim), in-process: accuracy floors on a
# few fixed scenes (default run; labelled integration, as it renders whole scenes) and the
# 100-scene sweep (slow).
anthesis_add_test(NAME vision_2d_sim_tests
  SOURCES vision_sim_test.cc
  DEPS anthesis::cli
  LABELS integration)
anthesis_add_test(NAME vision_2d_sim_slow_tests
  SOURCES vision_sim_slow_test.cc
  DEPS anthesis::cli
  LABELS slow
  TIMEOUT 1800)

# Depth and 3D localisation (issue 3): executable vision_stereo_tests.
set(VISION_STEREO_TEST_SOURCES
  census_test.cc
  disparity_test.cc
  disparity_metrics_test.cc
  guided_locate_test.cc
  guided_matching_test.cc
  region_depth_test.cc
  roi_schedule_test.cc
  sgm_test.cc
  stereo_kernels_test.cc
  stereo_matching_test.cc
  stereo_rectification_test.cc
  triangulation_test.cc
)
anthesis_add_test(NAME vision_stereo_tests
  SOURCES ${VISION_STEREO_TEST_SOURCES}
  DEPS anthesis::vision opencv_imgcodecs)
# Localisation on rendered pairs (the simulated world lives in anthesis::robot, the evaluation
# in anthesis::cli): accuracy floors on a fixed small set of scenes.
anthesis_add_test(NAME vision_stereo_locate_tests
  SOURCES flower_locator_test.cc
  DEPS anthesis::cli
  LABELS integration)
