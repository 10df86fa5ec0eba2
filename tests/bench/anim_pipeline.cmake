# anim_pipeline_bench: ns per joint per tick of sample(2 clips) + blend + FK + palette for
# 1..10000 CesiumMan / Fox instances, one thread. Run by hand (see README.md), never by ctest.
add_executable(anim_pipeline_bench "${CMAKE_CURRENT_LIST_DIR}/anim_pipeline_bench.cc")
posecast_defaults(anim_pipeline_bench)
target_link_libraries(anim_pipeline_bench PRIVATE posecast::anim posecast::anim_import
                      benchmark::benchmark)
target_compile_definitions(anim_pipeline_bench PRIVATE
                           POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}")
