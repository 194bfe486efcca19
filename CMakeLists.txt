cmake_minimum_required(VERSION 3.25)
project(anthesis VERSION 0.1.0 LANGUAGES C CXX)

# Anthesis: operator and calibration station for flower robots.
# Modules (one library each): calibration (root: camera models, base types), vision, robot, gui.
# Dependencies point one way: gui -> robot -> {vision, calibration}; vision -> calibration.

option(ANTHESIS_BUILD_GUI "Build the GLFW/ImGui/VTK station (needs a GL stack)" ON)
option(ANTHESIS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ANTHESIS_BUILD_BENCHMARKS "Build the Google Benchmark executable" ON)
option(ANTHESIS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ANTHESIS_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(ANTHESIS_FUZZ "Build the libFuzzer targets and their short runs (label fuzz; needs clang)" OFF)
set(ANTHESIS_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the real test data (chessboard-stereo, middlebury, flowers-real); tests skip when absent")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(scripts/cmake/anthesis.cmake)

# Flags every project target gets (not third-party code).
add_library(anthesis_build_flags INTERFACE)
target_compile_options(anthesis_build_flags INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(ANTHESIS_WERROR)
  target_compile_options(anthesis_build_flags INTERFACE -Werror)
endif()
if(ANTHESIS_SANITIZE)
  target_compile_options(anthesis_build_flags INTERFACE -fsanitize=address,undefined
                         -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(anthesis_build_flags INTERFACE -fsanitize=address,undefined)
endif()
# Hot loops are written to be auto-vectorised; let the compiler use the machine's SIMD width.
option(ANTHESIS_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
if(ANTHESIS_NATIVE)
  target_compile_options(anthesis_build_flags INTERFACE -march=native)
endif()
# Ceres (a static library here) and the other system libraries are built for generic x86-64,
# so their inlined Eigen code assumes 16-byte alignment. With -march=native (AVX-512) our
# Eigen would align to 64 and use its own aligned malloc; the linker then mixes the two
# inline versions (libceres.a carries weak copies) and memory allocated one way is freed the other.
# One Eigen alignment everywhere avoids it; the vector code still uses the wide registers.
target_compile_definitions(anthesis_build_flags INTERFACE EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)

find_package(Threads REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d videoio)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)

add_subdirectory(calibration)
add_subdirectory(vision)
add_subdirectory(robot)
add_subdirectory(gui)

if(ANTHESIS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
