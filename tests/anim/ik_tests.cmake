# Snapshots of graph instances (anim/graph/snapshot.h) and IK jobs (anim/two_bone_ik_job.h).
posecast_add_test(graph_snapshot_test SOURCES graph_snapshot_test.cc LIBS posecast_graph)
if(TARGET posecast)
  add_dependencies(graph_snapshot_test posecast)  # the tool test runs build/server/posecast
endif()
posecast_add_test(ik_two_bone_test SOURCES ik_two_bone_test.cc LIBS posecast::anim)
posecast_add_test(ik_aim_test SOURCES ik_aim_test.cc LIBS posecast::anim)
# ChainIkJob on the default character (loaded through posecast_graph's LoadRig).
posecast_add_test(ik_chain_test SOURCES ik_chain_test.cc LIBS posecast_graph)
# Graph IK nodes ([[ik]]), target slots, vec3 parameters; counts operator new for the tick test.
posecast_add_test(graph_ik_test SOURCES graph_ik_test.cc LIBS posecast_graph)
target_link_libraries(graph_ik_test PRIVATE posecast_alloc_counter)
if(TARGET posecast)
  add_dependencies(graph_ik_test posecast)  # one test runs build/server/posecast graph run
endif()
