# posecast::client — connects to posecastd, negotiates, fetches and caches rig assets by content
# hash, subscribes, decodes frames into a jitter buffer and interpolates palettes at render time.
# No animation logic: it only rebuilds palettes from frames.
file(GLOB POSECAST_CLIENT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_client STATIC ${POSECAST_CLIENT_SOURCES})
add_library(posecast::client ALIAS posecast_client)
posecast_defaults(posecast_client)
target_link_libraries(posecast_client PUBLIC posecast_protocol glm::glm)
