# Tests mirror the libraries: tests/anim, tests/protocol, tests/server, tests/input, ...
# Fuzz targets (tests/fuzz) double as corpus-replay tests; benchmarks (tests/bench) are built
# but never run by ctest.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(posecast_test_support INTERFACE)
target_compile_definitions(posecast_test_support INTERFACE
  POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}"
  POSECAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  POSECAST_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_include_directories(posecast_test_support INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}")

# Counting global operator new/delete (tests/support/alloc_counter.h) for the allocation-free
# tests: an object library, so its replacements are always linked in.
add_library(posecast_alloc_counter OBJECT support/alloc_counter.cc)
posecast_defaults(posecast_alloc_counter)

# posecast_add_test(NAME SOURCES a.cc b.cc LIBS lib... [ENV_MOD "VAR=op:value"])
# ENV_MOD is a ctest ENVIRONMENT_MODIFICATION for every test of the executable.
function(posecast_add_test name)
  cmake_parse_arguments(ARG "" "ENV_MOD" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  posecast_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} posecast_test_support GTest::gtest
                        GTest::gmock GTest::gtest_main Threads::Threads)
  set(env_mod "")
  if(ARG_ENV_MOD)
    set(env_mod ENVIRONMENT_MODIFICATION "${ARG_ENV_MOD}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "POSECAST_BINARY_DIR=${PROJECT_BINARY_DIR}"
                       ${env_mod})
endfunction()

if(POSECAST_BUILD_TESTS AND NOT POSECAST_FUZZ)
  foreach(sub anim cli protocol server input vmc client view web netsim soak)
    if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt")
      add_subdirectory(${sub})
    endif()
  endforeach()
endif()
add_subdirectory(fuzz)
if(POSECAST_BUILD_BENCHMARKS AND NOT POSECAST_FUZZ AND NOT POSECAST_SANITIZE)
  add_subdirectory(bench)
endif()

if(POSECAST_BUILD_TESTS AND NOT POSECAST_FUZZ)
  add_test(NAME layering COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh"
           "${PROJECT_SOURCE_DIR}")
  add_test(NAME layering_rules COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/check_layering_test.sh")
endif()
