# Snapshots of graph instances (anim/graph/snapshot.h), the IK jobs (anim/*_ik_job.h), ChainIkJob
# on the default character, and graph IK nodes ([[ik]]), target slots and vec3 parameters.
foreach(name graph_snapshot ik_two_bone ik_aim ik_chain graph_ik)
  list(APPEND POSECAST_ANIM_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/${name}_test.cc)
endforeach()
list(APPEND POSECAST_ANIM_TEST_LIBS posecast_graph)
