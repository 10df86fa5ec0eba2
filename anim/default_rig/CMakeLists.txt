# posecast_default_rig — the embedded default character, generated in code (offline tier).
file(GLOB POSECAST_DEFAULT_RIG_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_default_rig STATIC ${POSECAST_DEFAULT_RIG_SOURCES})
add_library(posecast::default_rig ALIAS posecast_default_rig)
posecast_defaults(posecast_default_rig)
target_link_libraries(posecast_default_rig PUBLIC posecast::anim
                      PRIVATE nlohmann_json::nlohmann_json)
