anthesis_add_test(NAME calibration_tests
  SOURCES
    camera_model_test.cc
  DEPS anthesis::calibration)
