# posecast::protocol — the wire contract: bytes in, bytes out. GLM, zlib for the datagram
# checksum's CRC-32 and OpenSSL's libcrypto for SHA-256 / HMAC (crypto.h, shared by the daemon and
# the client): no sockets, clocks, devices or tick loops (see PROTOCOL.md).
file(GLOB POSECAST_PROTOCOL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(posecast_protocol STATIC ${POSECAST_PROTOCOL_SOURCES})
add_library(posecast::protocol ALIAS posecast_protocol)
posecast_defaults(posecast_protocol)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(posecast_protocol PUBLIC glm::glm PRIVATE ZLIB::ZLIB OpenSSL::Crypto)
