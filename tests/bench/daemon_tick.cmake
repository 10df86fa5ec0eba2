# daemon_tick_bench: the Engine's tick on a manual clock, one thread, no sockets: CPU per Fox
# entity per tick with nobody subscribed (hold it against graph_bench's BM_FoxGraph of the same
# session) and CPU per (viewer, entity) pair per tick. Run by hand:
#   build/tests/bench/daemon_tick_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
add_executable(daemon_tick_bench "${CMAKE_CURRENT_LIST_DIR}/daemon_tick_bench.cc")
posecast_defaults(daemon_tick_bench)
target_link_libraries(daemon_tick_bench PRIVATE posecast_daemon benchmark::benchmark)
target_compile_definitions(daemon_tick_bench PRIVATE POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}"
                           POSECAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
