// The resolve-and-connect loop the TCP connection and the UDP socket share.
#pragma once

#include <cstdint>
#include <string>

namespace posecast::client {

// Resolves host:port and returns a non-blocking, close-on-exec socket of `socktype`
// (SOCK_STREAM or SOCK_DGRAM) connected to the first address that accepts it; a stream socket
// waits up to timeout_ms per address. -1 with *error ("cannot <verb> to host:port: why") when
// none does.
int ConnectSocket(const std::string& host, uint16_t port, int socktype, int timeout_ms,
                  const char* verb, std::string* error);

}  // namespace posecast::client
