# Animation graphs (anim/graph): expressions, loading and validation, machines, poses, the tool.
posecast_add_test(graph_expression_test SOURCES graph_expression_test.cc LIBS posecast_graph)
posecast_add_test(graph_loader_test SOURCES graph_loader_test.cc LIBS posecast_graph)
posecast_add_test(graph_machine_test SOURCES graph_machine_test.cc LIBS posecast_graph)
posecast_add_test(graph_pose_test SOURCES graph_pose_test.cc LIBS posecast_graph)
posecast_add_test(graph_tool_test SOURCES graph_tool_test.cc LIBS posecast_graph nlohmann_json::nlohmann_json)
if(TARGET posecast)
  add_dependencies(graph_tool_test posecast)  # the test runs build/server/posecast graph ...
endif()
# Issue 5 (helper inert): joint overrides, procedural channels, inertialization.
posecast_add_test(graph_override_test SOURCES graph_override_test.cc LIBS posecast_graph)
posecast_add_test(graph_inertial_test SOURCES graph_inertial_test.cc LIBS posecast_graph)
posecast_add_test(graph_channel_test SOURCES graph_channel_test.cc LIBS posecast_graph)
