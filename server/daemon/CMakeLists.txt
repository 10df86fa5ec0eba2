# posecast_daemon: the fixed-tick daemon (tick loop, entities, sessions over TCP with standalone
# Asio, metrics, state directory) and the posecastd executable next to build/server/posecast.
file(GLOB POSECAST_DAEMON_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(REMOVE_ITEM POSECAST_DAEMON_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/rig_asset.cc")
# The rigs a daemon serves, as every user of them builds them (the daemon, the codec tests and
# benchmarks on real assets): asset bytes, skeleton and clips, the stream codec and H.
add_library(posecast_rig_asset STATIC rig_asset.cc)
posecast_defaults(posecast_rig_asset)
target_link_libraries(posecast_rig_asset
  PUBLIC posecast::anim posecast_graph posecast_protocol posecast_anim_import posecast_default_rig)
add_library(posecast_daemon STATIC ${POSECAST_DAEMON_SOURCES})
add_library(posecast::daemon ALIAS posecast_daemon)
posecast_defaults(posecast_daemon)
# Debian's libasio-dev is header-only without a CMake config.
find_path(POSECAST_ASIO_INCLUDE_DIR asio.hpp REQUIRED)
target_include_directories(posecast_daemon SYSTEM PUBLIC "${POSECAST_ASIO_INCLUDE_DIR}")
target_compile_definitions(posecast_daemon PUBLIC ${POSECAST_ASIO_DEFINITIONS})
target_link_libraries(posecast_daemon
  PUBLIC posecast_rig_asset posecast::anim posecast_graph posecast_protocol posecast_anim_import
         posecast_default_rig posecast_input posecast_vmc Threads::Threads
  PRIVATE tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

add_executable(posecastd "${CMAKE_CURRENT_SOURCE_DIR}/../posecastd_main.cc")
posecast_defaults(posecastd)
target_link_libraries(posecastd PRIVATE posecast_daemon posecast::cli)
set_target_properties(posecastd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/server)
