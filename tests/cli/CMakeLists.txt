# End-to-end tests of the `anthesis` binary as a user runs it (label: integration).
# Each area adds its *_cli_test.cc to its own list.

set(CLI_TEST_COMMON_SOURCES
  version_test.cc
)
set(CLI_TEST_VISION_SOURCES
  vision_cli_test.cc
  scene_cli_test.cc
)
set(CLI_TEST_STEREO_SOURCES
  stereo_cli_test.cc
  locate_cli_test.cc
)
set(CLI_TEST_CALIBRATION_SOURCES
  calibration_cli_test.cc
)
set(CLI_TEST_RIG_SOURCES
  rig_cli_test.cc
)

anthesis_add_test(NAME cli_tests
  SOURCES ${CLI_TEST_COMMON_SOURCES} ${CLI_TEST_VISION_SOURCES} ${CLI_TEST_STEREO_SOURCES}
          ${CLI_TEST_CALIBRATION_SOURCES} ${CLI_TEST_RIG_SOURCES}
  DEPS anthesis::calibration nlohmann_json::nlohmann_json opencv_imgcodecs
  LABELS integration)
add_dependencies(cli_tests anthesis)

# Stereo helpers of the CLI library (PFM files): unit tests against anthesis::cli.
anthesis_add_test(NAME stereo_cli_unit_tests
  SOURCES pfm_io_test.cc
  DEPS anthesis::cli opencv_imgcodecs)
