# ik_bench: ns per TwoBoneIkJob / AimIkJob / ChainIkJob Run (matrices in, corrections out), the
# per-tick cost of one graph IK node (BM_GraphTick*: arg 1 active minus arg 0 idle), and the
# cost of a graph-instance Snapshot / Restore on the default graph.
# Run by hand, never by ctest:
#   build/tests/bench/ik_bench --benchmark_min_time=0.5
add_executable(ik_bench "${CMAKE_CURRENT_LIST_DIR}/ik_bench.cc")
posecast_defaults(ik_bench)
target_link_libraries(ik_bench PRIVATE posecast_graph benchmark::benchmark)
