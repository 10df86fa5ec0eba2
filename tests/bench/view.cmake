# CPU skinning throughput and headless frame time (client/skinning, client/view).
add_executable(view_bench "${CMAKE_CURRENT_LIST_DIR}/view_bench.cc")
posecast_defaults(view_bench)
target_link_libraries(view_bench PRIVATE posecast::render posecast::skinning posecast::mesh_asset
                      posecast::anim posecast::default_rig benchmark::benchmark GTest::gtest)
target_include_directories(view_bench PRIVATE "${PROJECT_SOURCE_DIR}/tests")
target_compile_definitions(view_bench PRIVATE POSECAST_SHARED_DIR="${POSECAST_SHARED_DIR}"
                           POSECAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}" POSECAST_BINARY_DIR="${PROJECT_BINARY_DIR}")
