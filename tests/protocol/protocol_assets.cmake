# Codec tests on the shared glTF assets and the default character (need the importer, the
# runtime jobs and the default rig).
if(TARGET posecast_rig_asset)
  posecast_add_test(protocol_asset_codec_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/asset_codec_test.cc
    LIBS posecast_protocol posecast_rig_asset posecast::anim)
endif()
