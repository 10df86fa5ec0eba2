# posecast::anim — the per-tick runtime (GLM only: no file formats, sockets or devices).
file(GLOB POSECAST_ANIM_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_anim STATIC ${POSECAST_ANIM_SOURCES})
add_library(posecast::anim ALIAS posecast_anim)
posecast_defaults(posecast_anim)
target_link_libraries(posecast_anim PUBLIC glm::glm)

# Offline tiers, each its own folder and library: import (tinygltf), the generated default
# character, and the graph (state machine) layer.
foreach(sub import default_rig graph)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt")
    add_subdirectory(${sub})
  endif()
endforeach()
