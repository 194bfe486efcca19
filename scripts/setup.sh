#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine:
#   scripts/setup.sh run    install what is missing, build, start the station's main job
#   scripts/setup.sh test   install what is missing, build, run every test suite
# Options for test: --all (also the slow suites). With CI=true, test also builds once with
# AddressSanitizer + UndefinedBehaviorSanitizer and runs the unit tests under them, and turns
# warnings into errors.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
mode="${1:-run}"
shift || true
jobs="$(nproc 2>/dev/null || echo 2)"

# Debian 12 packages the build, the tests and the station need.
packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libopencv-dev libeigen3-dev libceres-dev libvtk9-dev libglfw3-dev libimgui-dev libstb-dev
  libsqlite3-dev libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev
  libyaml-cpp-dev libspdlog-dev
  xvfb xauth libgl1-mesa-dri libgl-dev libegl-dev
)

install_missing() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "setup: installing ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# build DIR [cmake options...]
build() {
  local dir="$1"
  shift
  local werror=OFF
  [ "${CI:-}" = "true" ] && werror=ON
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DANTHESIS_WERROR="$werror" "$@"
  cmake --build "$dir" -j "$jobs"
}

case "$mode" in
  run)
    install_missing
    build build
    # The station GUI on the simulated rig when there is a display; the headless detection
    # demo on a rendered scene otherwise (a server, a CI box, an ssh session).
    if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
      exec build/bin/anthesis "$@"
    fi
    echo "setup: no display; running the headless demo (build/bin/anthesis demo)"
    exec build/bin/anthesis demo
    ;;
  test)
    all=0
    for arg in "$@"; do
      case "$arg" in
        --all) all=1 ;;
        *) echo "setup: unknown option '$arg'" >&2; exit 2 ;;
      esac
    done
    install_missing
    build build
    label_filter=(-LE slow)
    [ "$all" -eq 1 ] && label_filter=()
    ctest --test-dir build "${label_filter[@]}" -j "$jobs" --output-on-failure --timeout 600
    if [ "${CI:-}" = "true" ]; then
      # Sanitizer pass: only the unit-test executables (and the libraries they need), at -O1
      # with line tables (-g1), to keep CI short. GCC 12 reports false -Wmaybe-uninitialized
      # under the sanitizers, so no -Werror here: the release build above has it.
      cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DANTHESIS_SANITIZE=ON \
        -DANTHESIS_WERROR=OFF -DANTHESIS_BUILD_GUI=OFF -DANTHESIS_BUILD_BENCHMARKS=OFF
      cmake --build build-asan -j "$jobs" --target anthesis_unit_tests
      ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
        ctest --test-dir build-asan -L unit -j "$jobs" --output-on-failure --timeout 900
      # Short libFuzzer runs (label fuzz) when clang is there: only the fuzz targets are built.
      if command -v clang++-14 >/dev/null 2>&1; then
        cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DANTHESIS_FUZZ=ON \
          -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
          -DANTHESIS_BUILD_GUI=OFF -DANTHESIS_BUILD_BENCHMARKS=OFF
        cmake --build build-fuzz -j "$jobs" --target grbl_parser_fuzz
        ctest --test-dir build-fuzz -L fuzz --output-on-failure --timeout 300
      fi
    fi
    ;;
  *)
    echo "usage: scripts/setup.sh run|test [--all]" >&2
    exit 2
    ;;
esac
