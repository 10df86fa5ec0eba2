# pose_history_bench: the daemon's pose-query history (WorldHistory::Record) against the Fox
# graph tick it rides on, record and query cost. Run by hand, never by ctest:
#   build/tests/bench/pose_history_bench --benchmark_repetitions=5
if(TARGET posecast_daemon)
  add_executable(pose_history_bench "${CMAKE_CURRENT_LIST_DIR}/pose_history_bench.cc")
  posecast_defaults(pose_history_bench)
  target_link_libraries(pose_history_bench PRIVATE posecast_daemon benchmark::benchmark)
  target_compile_definitions(pose_history_bench PRIVATE POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}"
                             POSECAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
