# Network test kit: a fault-injecting link model on an injectable clock (loss, delay, jitter,
# reordering, duplication, corruption, outages; seeded), a UDP proxy on 127.0.0.1 built on it,
# the posecast-netsim tool, and the UDP streaming tests (simulated time + short loopback runs),
# all in one test executable.
add_library(posecast_netsim STATIC link.cc proxy.cc)
posecast_defaults(posecast_netsim)
target_include_directories(posecast_netsim PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/..")
target_link_libraries(posecast_netsim PUBLIC Threads::Threads)

add_executable(posecast-netsim netsim_main.cc)
posecast_defaults(posecast-netsim)
target_link_libraries(posecast-netsim PRIVATE posecast_netsim)

posecast_add_test(netsim_test
  SOURCES link_test.cc udp_core_test.cc udp_sim_test.cc udp_loopback_test.cc
  LIBS posecast_netsim posecast_daemon posecast_client nlohmann_json::nlohmann_json)
add_dependencies(netsim_test posecastd posecast)
