# gui: the `anthesis` binary. cli/ holds the headless subcommands (no GLFW/ImGui/VTK there);
# the station GUI (GLFW + Dear ImGui + VTK) builds when ANTHESIS_BUILD_GUI is on.

set(CLI_COMMON_SOURCES
  cli/cli_common.cc
  cli/commands.cc
  cli/version_command.cc
)

# 2D vision and the simulated scene (issue 2).
set(CLI_VISION_SOURCES
  cli/detect_command.cc
  cli/segment_command.cc
  cli/vision_json.cc
  cli/scene_command.cc
)

# Depth and 3D localisation (issue 3).
set(CLI_STEREO_SOURCES
  cli/bench_locate_command.cc
  cli/bench_stereo_command.cc
  cli/disparity_command.cc
  cli/locate_command.cc
  cli/locate_eval.cc
  cli/opencv_stereo.cc
  cli/pfm_io.cc
  cli/stereo_chart.cc
  cli/stereo_dataset.cc
)

# Calibration (issue 4).
set(CLI_CALIBRATION_SOURCES
)

# Rig: gantry, arm, emulators (issue 5).
set(CLI_RIG_SOURCES
)

anthesis_add_library(NAME cli
  SOURCES ${CLI_COMMON_SOURCES} ${CLI_VISION_SOURCES} ${CLI_STEREO_SOURCES}
          ${CLI_CALIBRATION_SOURCES} ${CLI_RIG_SOURCES}
  PUBLIC_DEPS anthesis::robot anthesis::vision anthesis::calibration CLI11::CLI11
              nlohmann_json::nlohmann_json opencv_imgcodecs
  PRIVATE_DEPS Ceres::ceres)
target_compile_definitions(anthesis_cli PRIVATE ANTHESIS_VERSION="${PROJECT_VERSION}")

add_executable(anthesis main.cc)
target_link_libraries(anthesis PRIVATE anthesis::cli anthesis_build_flags)
