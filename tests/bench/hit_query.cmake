# hit_query_bench: hit queries against 100 and 10,000 default characters (queries per second on
# one core with the tick's scene kept, and the cost of the first query at a tick). By hand:
#   build/tests/bench/hit_query_bench --benchmark_repetitions=3
if(TARGET posecast_daemon)
  add_executable(hit_query_bench "${CMAKE_CURRENT_LIST_DIR}/hit_query_bench.cc")
  posecast_defaults(hit_query_bench)
  target_link_libraries(hit_query_bench PRIVATE posecast_daemon benchmark::benchmark)
endif()
