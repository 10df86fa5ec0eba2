# Google Benchmark programs: measured by hand (see README.md), never run by ctest.
find_package(benchmark REQUIRED)
file(GLOB POSECAST_BENCH_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_BENCH_LISTS})
  include(${list})
endforeach()
