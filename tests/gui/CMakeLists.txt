# GUI tests: the off-screen station under its own Xvfb (issue 6). Label: gui.
# The app layer (settings, actions, scripts, tasks, controller) is tested in-process (unit);
# the station itself is run off-screen on an Xvfb each test process starts (gui).
anthesis_add_test(NAME gui_unit_tests
  SOURCES action_test.cc script_test.cc settings_test.cc task_runner_test.cc
  DEPS anthesis::gui
  LABELS unit)

anthesis_add_test(NAME gui_tests
  SOURCES camera_test.cc gui_test_support.cc machine_test.cc scene_test.cc shell_test.cc
  DEPS nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc
  LABELS gui
  TIMEOUT 300)
add_dependencies(gui_tests anthesis)
