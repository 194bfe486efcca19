# One Google Benchmark executable for every module (one link, lean build):
#   build/bin/anthesis_benchmarks --benchmark_filter=Vision
# Each module adds its benchmark sources to its own list.

set(BENCH_COMMON_SOURCES
  camera_model_bench.cc
)
set(BENCH_VISION_2D_SOURCES
  vision_2d_bench.cc
)
set(BENCH_STEREO_SOURCES
  stereo_bench.cc
)
set(BENCH_CALIBRATION_SOURCES
  calibration_bench.cc
)
set(BENCH_ROBOT_SOURCES
  sim_render_bench.cc
  robot_bench.cc
)

anthesis_add_benchmark(NAME anthesis_benchmarks
  SOURCES ${BENCH_COMMON_SOURCES} ${BENCH_VISION_2D_SOURCES} ${BENCH_STEREO_SOURCES}
          ${BENCH_CALIBRATION_SOURCES} ${BENCH_ROBOT_SOURCES}
  DEPS anthesis::robot anthesis::vision anthesis::calibration benchmark::benchmark_main)
