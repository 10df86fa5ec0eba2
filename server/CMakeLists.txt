# Programs: `posecast` (the command-line tool: one CLI11 command line, a subcommand per
# commands/*.cc) and `posecastd` (daemon/).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/input/CMakeLists.txt")
  add_subdirectory(input)
endif()

file(GLOB POSECAST_CLI_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cc")
add_executable(posecast posecast_main.cc ${POSECAST_CLI_SOURCES})
posecast_defaults(posecast)
foreach(lib posecast_anim_import posecast_default_rig posecast_graph posecast_protocol
            posecast_input posecast_client)
  if(TARGET ${lib})
    target_link_libraries(posecast PRIVATE ${lib})
  endif()
endforeach()
target_link_libraries(posecast PRIVATE posecast::cli posecast::anim nlohmann_json::nlohmann_json
                      Threads::Threads)

# posecastd and its library (server/daemon/).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/daemon/CMakeLists.txt")
  add_subdirectory(daemon)
endif()

# Browser transport for posecastd (server/web/: websocketpp HTTP + WebSocket, --http).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/web/CMakeLists.txt")
  add_subdirectory(web)
endif()
