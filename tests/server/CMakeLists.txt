# Daemon tests, one executable: unit tests on simulated time (ManualClock, asserted in ticks),
# pose histories, and tests of the real posecastd and posecast programs on 127.0.0.1 with
# ephemeral ports: streaming and control, hostile peers, limits, SIGHUP reloads, the state
# directory and crash recovery, and the command-line tools that talk to a daemon.
posecast_add_test(server_test
  SOURCES tick_scheduler_test.cc outbox_test.cc config_test.cc engine_test.cc state_store_test.cc
          log_test.cc pose_history_test.cc reload_plan_test.cc integration_test.cc reload_test.cc
          state_dir_test.cc limits_test.cc cli_test.cc root_motion_test.cc hit_test.cc
  LIBS posecast_daemon posecast_client posecast_alloc_counter nlohmann_json::nlohmann_json)
add_dependencies(server_test posecastd posecast)
