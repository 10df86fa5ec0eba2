# HID report decoding and the pad mapping on real reports (reading-thread cost per report).
add_executable(input_decode_bench ${CMAKE_CURRENT_LIST_DIR}/input_decode_bench.cc)
posecast_defaults(input_decode_bench)
target_link_libraries(input_decode_bench PRIVATE posecast::input benchmark::benchmark)
target_compile_definitions(input_decode_bench PRIVATE
  POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}")
