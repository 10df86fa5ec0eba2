# Daemon tests: unit tests on simulated time (ManualClock, asserted in ticks) and loopback
# integration tests that start the real posecastd binary on 127.0.0.1 with an ephemeral port.
posecast_add_test(daemon_unit_test SOURCES tick_scheduler_test.cc outbox_test.cc config_test.cc
                  engine_test.cc state_store_test.cc log_test.cc LIBS posecast_daemon posecast_client
                  posecast_alloc_counter)
posecast_add_test(daemon_integration_test SOURCES integration_test.cc
                  LIBS posecast_daemon posecast_client)
add_dependencies(daemon_integration_test posecastd posecast)
