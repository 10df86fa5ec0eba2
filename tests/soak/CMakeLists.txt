# The soak (tests/soak/soak.py, run by hand: see README.md "Soak"): posecastd for a long time
# under churning viewers (TCP, UDP, WebSocket), entity churn, parameter sets, SIGHUPs, kill -9
# and restarts from --state-dir, and hostile traffic, reporting memory, descriptors, tick times,
# dropped frames, restarts survived and state lost. ctest runs its 10 s smoke (soak_smoke),
# which checks the machinery (restarts survived, no state lost, no crash, no sanitizer report),
# not the figures.
find_path(POSECAST_SOAK_WEBSOCKETPP_DIR websocketpp/client.hpp)
if(NOT TARGET posecastd OR NOT TARGET posecast_web OR NOT POSECAST_SOAK_WEBSOCKETPP_DIR)
  return()  # the soak needs the daemon with --http (websocketpp)
endif()
# websocketpp 0.8 does not build as C++20: the WebSocket viewers are one C++17 library.
add_library(posecast_soak_ws STATIC ws_viewers.cc)
posecast_defaults(posecast_soak_ws)
set_target_properties(posecast_soak_ws PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(posecast_soak_ws SYSTEM PRIVATE "${POSECAST_SOAK_WEBSOCKETPP_DIR}"
                                                           "${POSECAST_WEB_ASIO_INCLUDE_DIR}")
target_compile_definitions(posecast_soak_ws PRIVATE ${POSECAST_ASIO_DEFINITIONS})
target_link_libraries(posecast_soak_ws PRIVATE Threads::Threads)

add_executable(soak_load soak_load.cc)
posecast_defaults(soak_load)
target_link_libraries(soak_load PRIVATE posecast_soak_ws posecast_client posecast_protocol
                      nlohmann_json::nlohmann_json Threads::Threads)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  # Under the sanitizers a state write takes several times longer: the state-lost check allows
  # more than the interval for it, and the kill comes later so that something is old enough.
  set(sanitized "")
  if(POSECAST_SANITIZE)
    set(sanitized --slack 5 --kill-every 11 --seconds 15)
  endif()
  add_test(NAME soak_smoke
           COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/soak.py" --smoke
                   --posecastd "$<TARGET_FILE:posecastd>" --load "$<TARGET_FILE:soak_load>"
                   --shared "${POSECAST_SHARED_DIR}" ${sanitized}
                   --out "${CMAKE_CURRENT_BINARY_DIR}/soak_smoke.json")
  # 77: the shared Fox asset is missing outside CI (skipped, not passed). RUN_SERIAL: it loads
  # both cores on purpose; beside it, the lossy-link latency tests measured the soak, not the
  # link (CI: p99 279 ms through a 50 +- 30 ms link that gives 79 ms alone).
  set_tests_properties(soak_smoke PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()
