# posecast::protocol — the wire contract: bytes in, bytes out. GLM only: no sockets, clocks,
# devices or tick loops (see PROTOCOL.md).
file(GLOB POSECAST_PROTOCOL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_protocol STATIC ${POSECAST_PROTOCOL_SOURCES})
add_library(posecast::protocol ALIAS posecast_protocol)
posecast_defaults(posecast_protocol)
target_link_libraries(posecast_protocol PUBLIC glm::glm)
