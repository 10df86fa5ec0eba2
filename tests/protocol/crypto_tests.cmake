# protocol/crypto.h: SHA-256 and HMAC-SHA256 (libcrypto) against the published test vectors.
posecast_add_test(protocol_crypto_test SOURCES ${CMAKE_CURRENT_LIST_DIR}/crypto_test.cc
                  LIBS posecast_protocol)
