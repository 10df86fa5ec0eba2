cmake_minimum_required(VERSION 3.25)
project(posecast VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the figures in README.md are measured on Release builds.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(POSECAST_BUILD_TESTS "Build the test suite" ON)
option(POSECAST_BUILD_BENCHMARKS "Build the benchmarks under tests/bench" ON)
option(POSECAST_FUZZ "Build libFuzzer targets (needs clang with libclang-rt)" OFF)
option(POSECAST_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
set(POSECAST_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "Folder with shared test assets (assets/, hid/)")

# Asio's configuration, the same in every translation unit that includes it (an ODR matter:
# its inline allocation functions are configured by macros). ASIO_NO_DEPRECATED is not used:
# websocketpp needs Asio's deprecated names. ASIO_DISABLE_STD_ALIGNED_ALLOC: Asio decides
# between aligned_alloc/free and operator new/delete by whether libstdc++'s config was seen
# before its own, i.e. by include order; mixed, a handler allocated in one file was freed by
# another's code (ASan: alloc-dealloc-mismatch in the web server at -O1).
set(POSECAST_ASIO_DEFINITIONS ASIO_STANDALONE ASIO_DISABLE_STD_ALIGNED_ALLOC)

if(POSECAST_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(POSECAST_FUZZ)
  # Instrument everything for coverage; the fuzz targets add -fsanitize=fuzzer at link time.
  # Undefined behaviour is fatal (as in the sanitizer build): a report that only printed would
  # let the fuzzer carry on past it and the run end with status 0.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(glm REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(PkgConfig REQUIRED)

# Our code only: strict warnings, deterministic floating point (no contraction, no fast-math),
# so poses are bit-identical across build types.
function(posecast_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror -ffp-contract=off)
  target_include_directories(${target} PUBLIC "${PROJECT_SOURCE_DIR}")
endfunction()

add_subdirectory(anim)
foreach(dir protocol client server)
  if(EXISTS "${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()

if(POSECAST_BUILD_TESTS OR POSECAST_FUZZ OR POSECAST_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
