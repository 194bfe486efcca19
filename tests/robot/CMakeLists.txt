# Robot tests: tests/robot/<file>_test.cc mirrors robot/<file>.h.

# Simulated world and renderer (issue 2): executable robot_sim_world_tests.

# Rig: serial, GRBL client, emulator, kinematics, end-effectors (issue 5): executable robot_rig_tests.
anthesis_add_test(NAME robot_rig_tests
  SOURCES
    rig_profile_test.cc
  DEPS anthesis::robot)
