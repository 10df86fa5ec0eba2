# One fragment per test executable (*.cmake), so each part of anim/ adds its tests on its own.
file(GLOB POSECAST_ANIM_TEST_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_ANIM_TEST_LISTS})
  include(${list})
endforeach()
# The allocation-free tests count global operator new (tests/support/alloc_counter.h).
target_link_libraries(anim_allocation_test PRIVATE posecast_alloc_counter)
target_link_libraries(graph_pose_test PRIVATE posecast_alloc_counter)
