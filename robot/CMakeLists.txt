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

# Rig (issue 5): serial transport, GRBL client, emulator (sim/), kinematics, end-effectors, profiles.
set(ROBOT_RIG_SOURCES
)

anthesis_add_library(NAME robot
  SOURCES ${ROBOT_COMMON_SOURCES} ${ROBOT_SIM_WORLD_SOURCES} ${ROBOT_RIG_SOURCES}
  PUBLIC_DEPS anthesis::vision anthesis::calibration opencv_imgcodecs yaml-cpp)

# Simulated world: ground truth as JSON.
target_link_libraries(anthesis_robot PUBLIC nlohmann_json::nlohmann_json)
