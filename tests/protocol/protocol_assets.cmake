# Codec tests on the shared glTF assets and the default character (need the importer, the
# runtime jobs and the default rig).
if(TARGET posecast_rig_asset)
  list(APPEND POSECAST_PROTOCOL_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/asset_codec_test.cc
       ${CMAKE_CURRENT_LIST_DIR}/quantize_test.cc)
  list(APPEND POSECAST_PROTOCOL_TEST_LIBS posecast_rig_asset posecast::anim)
endif()
