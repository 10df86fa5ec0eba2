# protocol/crypto.h: SHA-256 and HMAC-SHA256 (libcrypto) against the published test vectors.
list(APPEND POSECAST_PROTOCOL_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/crypto_test.cc)
