# graph_bench: ns per instance per tick of the whole graph tick (machines, sampling, blending,
# layers, FK, palettes) for the default graph on the default character and the Fox example on
# Fox, 1..10000 instances, one thread and two. Run by hand, never by ctest:
#   build/tests/bench/graph_bench --benchmark_min_time=0.5
add_executable(graph_bench "${CMAKE_CURRENT_LIST_DIR}/graph_bench.cc")
posecast_defaults(graph_bench)
target_link_libraries(graph_bench PRIVATE posecast_graph benchmark::benchmark Threads::Threads)
target_compile_definitions(graph_bench PRIVATE POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}"
                           POSECAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
