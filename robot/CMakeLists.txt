# robot: the rig, real or simulated: camera sources, the simulated world (sim/), serial
# transport and GRBL client, arm kinematics, end-effectors, missions and the run store.

set(ROBOT_COMMON_SOURCES
  frame.cc
)

# Simulated world (issue 2): scene generation and the CPU renderer (sim/).
set(ROBOT_SIM_WORLD_SOURCES
  sim/world.cc
  sim/scene_generator.cc
  sim/chessboard_scene.cc
  sim/renderer.cc
  sim/stereo_views.cc
  sim/truth_json.cc
  sim/internal/scene_conditions.cc
  sim/internal/scene_geometry.cc
  sim/internal/shading.cc
  sim/internal/post_process.cc
  sim/internal/ray_table.cc
)

# Camera sources (issue 2/6): simulated camera, V4L2 device, video file, image folder.
set(ROBOT_CAMERA_SOURCES
  camera_source.cc
  sim_camera_source.cc
  capture_camera_sources.cc
)

# Rig (issue 5): serial transport, GRBL client, emulator (sim/), kinematics, end-effectors, profiles.
set(ROBOT_RIG_SOURCES
  approach_planner.cc
  arm_kinematics.cc
  end_effector.cc
  gcode.cc
  grbl_client.cc
  grbl_protocol.cc
  grbl_stream.cc
  internal/custom_baud.cc
  internal/yaml_reader.cc
  memory_transport.cc
  rig_profile.cc
  serial_port.cc
  sim/grbl_emulator.cc
  sim/grbl_machine.cc
  sim/pty.cc
)
# Built-in profiles (resources/rigs, resources/arms) are found here unless $ANTHESIS_RESOURCE_DIR says otherwise.
set_source_files_properties(rig_profile.cc PROPERTIES
  COMPILE_DEFINITIONS ANTHESIS_RESOURCE_DIR="${PROJECT_SOURCE_DIR}/resources")

anthesis_add_library(NAME robot
  SOURCES ${ROBOT_COMMON_SOURCES} ${ROBOT_SIM_WORLD_SOURCES} ${ROBOT_RIG_SOURCES}
  PUBLIC_DEPS anthesis::vision anthesis::calibration opencv_imgcodecs yaml-cpp)
# The rig's emulator opens pseudo-terminals (openpty lives in libutil).
target_link_libraries(anthesis_robot PRIVATE util)
# g++ 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3 (GCC PR105329).
set_source_files_properties(${ROBOT_RIG_SOURCES} PROPERTIES COMPILE_OPTIONS -Wno-restrict)

# Simulated world (ground truth as JSON) and camera sources (OpenCV videoio with V4L2/FFmpeg).
target_sources(anthesis_robot PRIVATE ${ROBOT_CAMERA_SOURCES})
target_link_libraries(anthesis_robot PUBLIC nlohmann_json::nlohmann_json opencv_videoio)
