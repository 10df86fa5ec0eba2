# Client library tests (client/lib): jitter buffer, interpolation, address parsing. The client's
# behaviour against the real daemon is covered by tests/server/integration_test.cc.
posecast_add_test(client_lib_test SOURCES jitter_buffer_test.cc LIBS posecast_client)
