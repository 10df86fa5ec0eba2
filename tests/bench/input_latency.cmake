# Input-to-wire latency: report read by the hub -> frame with its effect taken by the writer.
add_executable(input_latency_bench ${CMAKE_CURRENT_LIST_DIR}/input_latency_bench.cc)
posecast_defaults(input_latency_bench)
target_link_libraries(input_latency_bench PRIVATE posecast_daemon posecast::input)
target_compile_definitions(input_latency_bench PRIVATE
  POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}")
