# Robot tests: tests/robot/<file>_test.cc mirrors robot/<file>.h.

# Simulated world and renderer (issue 2): executable robot_sim_world_tests.
anthesis_add_test(NAME robot_sim_world_tests
  SOURCES
    scene_generator_test.cc
    renderer_test.cc
    chessboard_scene_test.cc
    stereo_views_test.cc
    truth_json_test.cc
  DEPS anthesis::robot opencv_calib3d)

# Camera sources: simulated camera, V4L2 device, video file, image folder.
anthesis_add_test(NAME robot_camera_tests
  SOURCES
    camera_source_test.cc
  DEPS anthesis::robot)

# Rig: serial, GRBL client, emulator, kinematics, end-effectors (issue 5): executable robot_rig_tests.
anthesis_add_test(NAME robot_rig_tests
  SOURCES
    approach_planner_test.cc
    arm_kinematics_test.cc
    end_effector_test.cc
    fuzz/grbl_fuzz_harness.cc
    grbl_client_test.cc
    grbl_fuzz_replay_test.cc
    grbl_machine_test.cc
    grbl_protocol_test.cc
    grbl_stream_test.cc
    rig_profile_test.cc
  DEPS anthesis::robot)
# Client <-> emulator over real pseudo-terminals.
anthesis_add_test(NAME robot_rig_integration_tests
  SOURCES
    grbl_integration_test.cc
  DEPS anthesis::robot
  LABELS integration
  TIMEOUT 120)
# libFuzzer target for the GRBL parsers (clang only: -DANTHESIS_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++-14).
# It compiles the parser sources directly, so a fuzz build needs no other library built.
if(ANTHESIS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ANTHESIS_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_executable(grbl_parser_fuzz
    fuzz/grbl_parser_fuzz.cc
    fuzz/grbl_fuzz_harness.cc
    ${PROJECT_SOURCE_DIR}/robot/gcode.cc
    ${PROJECT_SOURCE_DIR}/robot/grbl_protocol.cc
    ${PROJECT_SOURCE_DIR}/robot/grbl_stream.cc
    ${PROJECT_SOURCE_DIR}/calibration/base/expected.cc)
  target_include_directories(grbl_parser_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(grbl_parser_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined)
  target_link_options(grbl_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  # A short run for CI: new inputs go to the build tree, the seeds in the source tree are read only.
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/fuzz-corpus)
  add_test(NAME grbl_parser_fuzz_short
    COMMAND grbl_parser_fuzz -max_total_time=20 -seed=1 -rss_limit_mb=1024 -print_final_stats=1
            -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/fuzz-
            ${CMAKE_CURRENT_BINARY_DIR}/fuzz-corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus)
  set_tests_properties(grbl_parser_fuzz_short PROPERTIES LABELS fuzz TIMEOUT 120)
endif()
# g++ 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3 (GCC PR105329).
set_target_properties(robot_rig_tests robot_rig_integration_tests PROPERTIES COMPILE_OPTIONS -Wno-restrict)
