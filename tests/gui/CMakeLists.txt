# GUI tests: the off-screen station under its own Xvfb (issue 6). Label: gui.
# The app layer (settings, actions, scripts, tasks, controller) is tested in-process (unit);
# the station itself is run off-screen on an Xvfb each test process starts (gui).
anthesis_add_test(NAME gui_unit_tests
  SOURCES action_test.cc hand_eye_poses_test.cc reach_checker_test.cc script_test.cc settings_test.cc task_runner_test.cc
  DEPS anthesis::gui
  LABELS unit)

anthesis_add_test(NAME gui_tests
  SOURCES binocular_test.cc calibration_test.cc camera_mounting_test.cc camera_test.cc camera_to_rig_test.cc gui_test_support.cc hand_eye_test.cc scene_test.cc
          goto_test.cc shell_test.cc stereo_calibration_test.cc
  DEPS anthesis::gui anthesis::calibration anthesis::robot nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc
  LABELS gui
  TIMEOUT 300)
add_dependencies(gui_tests anthesis)

# The continuous-jog dead-man stops a jog when the UI misses the rig's heartbeat (150 ms on the
# simulated rig), so the machine test needs UI frames shorter than that: it runs alone.
add_executable(gui_machine_tests machine_test.cc gui_test_support.cc)
target_link_libraries(gui_machine_tests PRIVATE anthesis::gui nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc
                                                anthesis_test_support GTest::gmock_main anthesis_build_flags)
gtest_discover_tests(gui_machine_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS gui TIMEOUT 300 RUN_SERIAL TRUE)
add_dependencies(gui_machine_tests anthesis)
