# protocol/ tests, one executable: messages and framing, rejection of bad bytes, the palette
# codecs on synthetic rigs, the stream sender and receiver with the block cache, allocation-free
# encoding, and the fragments (*.cmake): crypto, and (when the importer and the default
# character exist) the codecs on real assets.
set(POSECAST_PROTOCOL_TEST_SOURCES messages_test.cc reject_test.cc codec_test.cc model_codec_test.cc
    block_cache_test.cc stream_test.cc allocation_test.cc)
set(POSECAST_PROTOCOL_TEST_LIBS posecast_protocol)
file(GLOB POSECAST_PROTOCOL_TEST_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_PROTOCOL_TEST_LISTS})
  include(${list})
endforeach()
posecast_add_test(protocol_test SOURCES ${POSECAST_PROTOCOL_TEST_SOURCES}
                  LIBS ${POSECAST_PROTOCOL_TEST_LIBS} posecast_alloc_counter)
