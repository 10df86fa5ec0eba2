# Controller input tests, one executable: HID descriptors and decoders, the handshake protocols,
# the hub and pad mappings, `posecast hid` (replay, list, monitor), the daemon's bindings, replay
# source and takes (server/daemon/{bindings,puppet,take}), and live puppeteering end to end with
# the real posecastd and posecast programs.
posecast_add_test(input_test
  SOURCES descriptor_test.cc decoder_test.cc recordings_test.cc protocol_test.cc hub_test.cc
          pad_mapping_test.cc sdl_mapping_test.cc replay_cli_test.cc hid_cli_test.cc
          bindings_test.cc live_test.cc sony_bt_test.cc
  LIBS posecast::input posecast_daemon posecast_graph posecast_client nlohmann_json::nlohmann_json
       posecast_alloc_counter)
if(TARGET posecast AND TARGET posecastd)
  add_dependencies(input_test posecast posecastd)
endif()
