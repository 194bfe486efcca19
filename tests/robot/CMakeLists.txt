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

# Rig: serial, GRBL client, emulator, kinematics, end-effectors (issue 5): executable robot_rig_tests.
anthesis_add_test(NAME robot_rig_tests
  SOURCES
    grbl_machine_test.cc
    rig_profile_test.cc
  DEPS anthesis::robot)
# Client <-> emulator over real pseudo-terminals.
anthesis_add_test(NAME robot_rig_integration_tests
  SOURCES
    grbl_integration_test.cc
  DEPS anthesis::robot
  LABELS integration
  TIMEOUT 120)
# g++ 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3 (GCC PR105329).
set_target_properties(robot_rig_tests robot_rig_integration_tests PROPERTIES COMPILE_OPTIONS -Wno-restrict)
