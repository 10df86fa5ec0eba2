# ik_bench: ns per TwoBoneIkJob::Run (the per-tick cost of one two-bone IK solve, matrices in,
# corrections out) and the cost of a graph-instance Snapshot / Restore on the default graph.
# Run by hand, never by ctest:
#   build/tests/bench/ik_bench --benchmark_min_time=0.5
add_executable(ik_bench "${CMAKE_CURRENT_LIST_DIR}/ik_bench.cc")
posecast_defaults(ik_bench)
target_link_libraries(ik_bench PRIVATE posecast_graph benchmark::benchmark)
