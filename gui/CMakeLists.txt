# gui: the `anthesis` binary. cli/ holds the headless subcommands (no GLFW/ImGui/VTK there);
# the station GUI (GLFW + Dear ImGui + VTK) builds when ANTHESIS_BUILD_GUI is on.

set(CLI_COMMON_SOURCES
  cli/cli_common.cc
  cli/commands.cc
  cli/version_command.cc
)

# 2D vision and the simulated scene (issue 2).
set(CLI_VISION_SOURCES
  cli/bench_segment_real_command.cc
  cli/bench_vision_command.cc
  cli/demo_command.cc
  cli/detect_command.cc
  cli/plots.cc
  cli/segment_command.cc
  cli/vision_eval.cc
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
  cli/bench_calibration_command.cc
  cli/calib_command.cc
  cli/calib_rig_command.cc
  cli/calibrate_command.cc
  cli/calibration_json.cc
)

# Rig: gantry, arm, emulators (issue 5).
set(CLI_RIG_SOURCES
  cli/arm_command.cc
  cli/gantry_command.cc
  cli/rig_cli.cc
  cli/sim_command.cc
)
# g++ 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3 (GCC PR105329).
set_source_files_properties(${CLI_RIG_SOURCES} PROPERTIES COMPILE_OPTIONS -Wno-restrict)

anthesis_add_library(NAME cli
  SOURCES ${CLI_COMMON_SOURCES} ${CLI_VISION_SOURCES} ${CLI_STEREO_SOURCES}
          ${CLI_CALIBRATION_SOURCES} ${CLI_RIG_SOURCES}
  PUBLIC_DEPS anthesis::robot anthesis::vision anthesis::calibration CLI11::CLI11
              nlohmann_json::nlohmann_json opencv_imgcodecs
  PRIVATE_DEPS Ceres::ceres)
target_compile_definitions(anthesis_cli PRIVATE ANTHESIS_VERSION="${PROJECT_VERSION}")

# Station GUI (issue 6): GLFW + Dear ImGui + VTK; app state, actions and controller (app/),
# the window and frame around the panels (shell/), panels (panels/), the VTK scene (vtk/), and
# the off-screen scripts (script/). Only this library includes GLFW, ImGui or VTK.
if(ANTHESIS_BUILD_GUI)
  find_package(glfw3 3.3 REQUIRED)
  find_package(OpenGL REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
  # Debian's VTK 9.1 package links VTK::mpi to MPI::MPI_C even when no MPI is installed; the
  # components used here never call MPI, so an empty target satisfies the link interface.
  if(NOT TARGET MPI::MPI_C)
    add_library(MPI::MPI_C INTERFACE IMPORTED)
  endif()
  find_package(VTK 9.1 REQUIRED COMPONENTS
    CommonCore CommonDataModel CommonExecutionModel CommonMath FiltersSources
    InteractionStyle RenderingCore RenderingOpenGL2 RenderingUI)

  # ImGui's GLFW and OpenGL3 backends ship as sources with libimgui-dev.
  set(IMGUI_BACKENDS_DIR /usr/share/doc/libimgui-dev/examples/backends)
  add_library(anthesis_imgui_backends STATIC
    ${IMGUI_BACKENDS_DIR}/imgui_impl_glfw.cpp
    ${IMGUI_BACKENDS_DIR}/imgui_impl_opengl3.cpp)
  target_include_directories(anthesis_imgui_backends PUBLIC /usr/include/imgui /usr/include/imgui/backends)
  target_link_libraries(anthesis_imgui_backends PUBLIC PkgConfig::IMGUI glfw OpenGL::GL ${CMAKE_DL_LIBS})

  set(GUI_APP_SOURCES
    app/action.cc
    app/app_state.cc
    app/arm_board.cc
    app/calibration_service.cc
    app/calibration_view.cc
    app/camera_service.cc
    app/controller.cc
    app/controller_calibration.cc
    app/controller_goto.cc
    app/controller_hand_eye.cc
    app/controller_machine.cc
    app/controller_pair.cc
    app/controller_rig_calibration.cc
    app/frame_sources.cc
    app/goto_planner.cc
    app/hand_eye_poses.cc
    app/hand_eye_view.cc
    app/machine_service.cc
    app/pair_locator.cc
    app/persistence.cc
    app/reach_checker.cc
    app/rig_board.cc
    app/rig_calibration_view.cc
    app/rig_geometry.cc
    app/rig_state.cc
    app/scene_content.cc
    app/settings.cc
    app/sim_world.cc
    app/stereo_board_source.cc
    app/task_runner.cc
    app/thread_priority.cc
  )
  set(GUI_SCRIPT_SOURCES
    script/condition.cc
    script/script.cc
    script/script_runner.cc
  )
  set(GUI_SHELL_SOURCES
    shell/dock_layout.cc
    shell/shell_widgets.cc
    shell/texture.cc
    shell/window.cc
    station.cc
  )
  set(GUI_VTK_SOURCES
    vtk/scene_actors.cc
    vtk/vtk_shapes.cc
    vtk/vtk_viewport.cc
  )
  set(GUI_PANEL_SOURCES
    panels/calibration_panel.cc
    panels/camera_panel.cc
    panels/log_panel.cc
    panels/machine_panel.cc
    panels/panel_registry.cc
    panels/scene_panel.cc
    panels/settings_panel.cc
  )
  anthesis_add_library(NAME gui
    SOURCES ${GUI_APP_SOURCES} ${GUI_SCRIPT_SOURCES} ${GUI_SHELL_SOURCES} ${GUI_VTK_SOURCES}
            ${GUI_PANEL_SOURCES}
    PUBLIC_DEPS anthesis::cli anthesis::robot anthesis::vision anthesis::calibration
                nlohmann_json::nlohmann_json CLI11::CLI11 opencv_imgcodecs
    PRIVATE_DEPS anthesis_imgui_backends ${VTK_LIBRARIES} Threads::Threads)
  vtk_module_autoinit(TARGETS anthesis_gui MODULES ${VTK_LIBRARIES})
endif()

add_executable(anthesis main.cc)
target_link_libraries(anthesis PRIVATE anthesis::cli anthesis_build_flags)
if(ANTHESIS_BUILD_GUI)
  target_link_libraries(anthesis PRIVATE anthesis::gui)
  target_compile_definitions(anthesis PRIVATE ANTHESIS_HAVE_GUI=1)
endif()
