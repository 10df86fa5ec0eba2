# VMC (server/vmc/): the humanoid mapping, OSC coding, the marionette rules on simulated time and
# the socket side on loopback (vmc_unit_test); posecastd with liblo's own oscdump / oscsend and
# two daemons in a round trip, the vmc config tables and the daemon's glue (vmc_daemon_test).
posecast_add_test(vmc_unit_test
  SOURCES humanoid_test.cc osc_codec_test.cc marionette_test.cc link_test.cc
  LIBS posecast_vmc posecast_rig_asset posecast_alloc_counter PkgConfig::LIBLO)
posecast_add_test(vmc_daemon_test
  SOURCES vmc_config_test.cc vmc_daemon_test.cc
  LIBS posecast_daemon posecast_client posecast_alloc_counter PkgConfig::LIBLO
       nlohmann_json::nlohmann_json)
if(TARGET posecast AND TARGET posecastd)
  add_dependencies(vmc_daemon_test posecast posecastd)
endif()
