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
