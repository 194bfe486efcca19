# Robot tests: tests/robot/<file>_test.cc mirrors robot/<file>.h.

# Simulated world and renderer (issue 2): executable robot_sim_world_tests.

# Rig: serial, GRBL client, emulator, kinematics, end-effectors (issue 5): executable robot_rig_tests.
anthesis_add_test(NAME robot_rig_tests
  SOURCES
    approach_planner_test.cc
    arm_kinematics_test.cc
    end_effector_test.cc
    grbl_client_test.cc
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
# g++ 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3 (GCC PR105329).
set_target_properties(robot_rig_tests robot_rig_integration_tests PROPERTIES COMPILE_OPTIONS -Wno-restrict)
