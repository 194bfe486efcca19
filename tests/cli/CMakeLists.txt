# End-to-end tests of the `anthesis` binary as a user runs it.
anthesis_add_test(NAME cli_tests
  SOURCES
    version_test.cc
  DEPS anthesis::calibration
  LABELS integration)
add_dependencies(cli_tests anthesis)
