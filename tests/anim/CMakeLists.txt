# One test executable for all of anim/ (one link and one test discovery per folder, not per
# file). Each part of anim/ lists its tests in a fragment (*.cmake) that appends to
# POSECAST_ANIM_TEST_SOURCES and POSECAST_ANIM_TEST_LIBS.
set(POSECAST_ANIM_TEST_SOURCES "")
set(POSECAST_ANIM_TEST_LIBS posecast::anim)
file(GLOB POSECAST_ANIM_TEST_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_ANIM_TEST_LISTS})
  include(${list})
endforeach()
list(REMOVE_DUPLICATES POSECAST_ANIM_TEST_LIBS)
# The allocation-free tests count global operator new (tests/support/alloc_counter.h).
posecast_add_test(anim_test SOURCES ${POSECAST_ANIM_TEST_SOURCES}
                  LIBS ${POSECAST_ANIM_TEST_LIBS} posecast_alloc_counter)
# The CLI tests run build/server/posecast (eval, graph run, export-default).
if(TARGET posecast)
  add_dependencies(anim_test posecast)
endif()
