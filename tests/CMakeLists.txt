# Test suites mirror the modules: tests/<module>/..._test.cc, one executable per module.
# Labels: unit (fast, default, also run under sanitizers), integration (real processes, ptys,
# files; default), gui (off-screen GUI under its own Xvfb; default when the GUI is built),
# slow (accuracy sweeps and long runs; only with `scripts/setup.sh test --all`).
add_library(anthesis_test_support STATIC support/test_data.cc)
target_include_directories(anthesis_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(anthesis_test_support PUBLIC GTest::gtest anthesis_build_flags)
# Defaults baked in at build time; the environment variables of the same names override them.
target_compile_definitions(anthesis_test_support PRIVATE
  ANTHESIS_DEFAULT_DATA_DIR="${ANTHESIS_DATA_DIR}"
  ANTHESIS_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ANTHESIS_DEFAULT_BINARY="${PROJECT_BINARY_DIR}/bin/anthesis")

add_subdirectory(calibration)
add_subdirectory(vision)
add_subdirectory(robot)
add_subdirectory(cli)
if(ANTHESIS_BUILD_GUI)
  add_subdirectory(gui)
endif()

if(ANTHESIS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
