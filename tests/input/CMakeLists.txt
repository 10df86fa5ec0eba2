posecast_add_test(input_hid_test
  SOURCES descriptor_test.cc decoder_test.cc recordings_test.cc
  LIBS posecast::input)
posecast_add_test(input_protocol_test
  SOURCES protocol_test.cc
  LIBS posecast::input)
posecast_add_test(input_hub_test
  SOURCES hub_test.cc pad_mapping_test.cc sdl_mapping_test.cc
  LIBS posecast::input)
posecast_add_test(input_replay_cli_test
  SOURCES replay_cli_test.cc
  LIBS posecast::input nlohmann_json::nlohmann_json)
if(TARGET posecast)
  add_dependencies(input_replay_cli_test posecast)
endif()
# Controller bindings, the replay source and takes (server/daemon/{bindings,puppet,take}).
posecast_add_test(input_bindings_test
  SOURCES bindings_test.cc
  LIBS posecast_daemon posecast_graph posecast_alloc_counter)
posecast_add_test(input_live_test
  SOURCES live_test.cc
  LIBS posecast_daemon posecast_client posecast::input)
if(TARGET posecast AND TARGET posecastd)
  add_dependencies(input_live_test posecast posecastd)
endif()
posecast_add_test(input_sony_bt_test
  SOURCES sony_bt_test.cc
  LIBS posecast::input)
