# posecast::graph — animation graphs: TOML graph files, typed parameters and expressions, state
# machines, blend spaces, layers and events, evaluated per instance per tick on posecast::anim.
file(GLOB POSECAST_GRAPH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_graph STATIC ${POSECAST_GRAPH_SOURCES})
add_library(posecast::graph ALIAS posecast_graph)
posecast_defaults(posecast_graph)
target_link_libraries(posecast_graph PUBLIC posecast::anim PRIVATE tomlplusplus::tomlplusplus)
# Rigs from glTF files and the embedded default character (graph_rig.cc).
target_link_libraries(posecast_graph PUBLIC posecast_anim_import posecast_default_rig)
