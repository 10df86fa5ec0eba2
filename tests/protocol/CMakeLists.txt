# protocol/ tests: messages and framing, the palette codecs on synthetic rigs, and (when the
# importer and default character exist) on real assets.
posecast_add_test(protocol_messages_test SOURCES messages_test.cc LIBS posecast_protocol)
posecast_add_test(protocol_reject_test SOURCES reject_test.cc LIBS posecast_protocol)
posecast_add_test(protocol_codec_test SOURCES codec_test.cc LIBS posecast_protocol)
posecast_add_test(protocol_stream_test SOURCES block_cache_test.cc stream_test.cc LIBS posecast_protocol)
posecast_add_test(protocol_allocation_test SOURCES allocation_test.cc LIBS posecast_protocol
                  posecast_alloc_counter)
file(GLOB POSECAST_PROTOCOL_TEST_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_PROTOCOL_TEST_LISTS})
  include(${list})
endforeach()
