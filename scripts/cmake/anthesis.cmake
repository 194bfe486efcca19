# Build helpers: every library and test gets its flags, warnings and sanitizers here, once.

# anthesis_add_library(NAME name SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates anthesis_<name> with the alias anthesis::<name>; includes start at the repo root.
function(anthesis_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target anthesis_${ARG_NAME})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(anthesis::${ARG_NAME} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS}
                                          anthesis_build_flags)
endfunction()

# anthesis_add_test(NAME name SOURCES ... DEPS ... [LABELS unit|slow|integration|gui ...]
#                   [TIMEOUT seconds])
# One GoogleTest executable per call; every test case is registered with CTest and labelled.
function(anthesis_add_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} anthesis_test_support GTest::gmock_main
                                            anthesis_build_flags)
  # `anthesis_unit_tests` builds only what `ctest -L unit` runs (the sanitizer pass in CI).
  if("unit" IN_LIST ARG_LABELS)
    if(NOT TARGET anthesis_unit_tests)
      add_custom_target(anthesis_unit_tests)
    endif()
    add_dependencies(anthesis_unit_tests ${ARG_NAME})
  endif()
  gtest_discover_tests(${ARG_NAME}
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT})
endfunction()

# anthesis_add_benchmark(NAME name SOURCES ... DEPS ...): Google Benchmark executable, not a test.
function(anthesis_add_benchmark)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} benchmark::benchmark anthesis_build_flags)
endfunction()
