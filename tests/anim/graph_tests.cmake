# Animation graphs (anim/graph): expressions, loading and validation, machines, poses, the tool
# (build/server/posecast graph ...); joint overrides, procedural channels, inertialization.
foreach(name expression loader machine pose tool override inertial channel root_motion)
  list(APPEND POSECAST_ANIM_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/graph_${name}_test.cc)
endforeach()
list(APPEND POSECAST_ANIM_TEST_LIBS posecast_graph nlohmann_json::nlohmann_json)
