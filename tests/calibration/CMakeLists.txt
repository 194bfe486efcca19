# Calibration tests: tests/calibration/<file>_test.cc mirrors calibration/<file>.h.

# Base types and the camera model.
anthesis_add_test(NAME calibration_base_tests
  SOURCES
    camera_model_test.cc
  DEPS anthesis::calibration)

# Calibration engine (issue 4): executable calibration_engine_tests.
anthesis_add_test(NAME calibration_engine_tests
  SOURCES
    calibration_report_test.cc
    calibration_session_test.cc
    calibration_statistics_test.cc
    camera_file_test.cc
    chessboard_test.cc
    mono_calibration_test.cc
    real_chessboard_test.cc
    rig_calibration_test.cc
    sim_rendered_calibration_test.cc
    stereo_calibration_test.cc
    view_quality_test.cc
  DEPS anthesis::calibration anthesis::robot opencv_imgcodecs)

# Long statistical sweeps (label slow: `scripts/setup.sh test --all`).
anthesis_add_test(NAME calibration_engine_slow_tests
  SOURCES
    calibration_statistics_slow_test.cc
  DEPS anthesis::calibration
  LABELS slow
  TIMEOUT 1800)
