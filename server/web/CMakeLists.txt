# posecast_web: HTTP + WebSocket transport for browsers (websocketpp on standalone Asio).
# websocketpp (Debian libwebsocketpp-dev) is header-only; it uses Asio names that
# ASIO_NO_DEPRECATED hides; it takes Asio's configuration from POSECAST_ASIO_DEFINITIONS.
find_path(POSECAST_WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp)
find_path(POSECAST_WEB_ASIO_INCLUDE_DIR asio.hpp)
if(NOT POSECAST_WEBSOCKETPP_INCLUDE_DIR OR NOT POSECAST_WEB_ASIO_INCLUDE_DIR)
  message(WARNING "websocketpp or Asio not found (apt-get install libwebsocketpp-dev libasio-dev): "
                  "posecastd is built without --http")
  return()
endif()
add_library(posecast_web STATIC web_server.cc)
add_library(posecast::web ALIAS posecast_web)
posecast_defaults(posecast_web)
# websocketpp 0.8.2 names constructors with template-ids, which C++20 rejects (DR 2237); this
# one translation unit is C++17 (its header is plain C++17 as well).
set_target_properties(posecast_web PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(posecast_web SYSTEM PRIVATE "${POSECAST_WEBSOCKETPP_INCLUDE_DIR}"
                                                       "${POSECAST_WEB_ASIO_INCLUDE_DIR}")
target_compile_definitions(posecast_web PRIVATE ${POSECAST_ASIO_DEFINITIONS}
    POSECAST_WEB_DEFAULT_ROOT="${PROJECT_SOURCE_DIR}/client/web")
target_link_libraries(posecast_web PRIVATE Threads::Threads)
if(TARGET posecastd)
  target_link_libraries(posecastd PRIVATE posecast_web)
  target_compile_definitions(posecastd PRIVATE POSECAST_HAVE_WEB=1)
endif()
