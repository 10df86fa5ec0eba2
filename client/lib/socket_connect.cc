#include "client/lib/socket_connect.h"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace posecast::client {

namespace {
// connect(2) on a non-blocking socket: a stream socket's handshake is waited for.
bool ConnectOne(int fd, const addrinfo& a, int timeout_ms) {
  int ok = ::connect(fd, a.ai_addr, a.ai_addrlen);
  if (ok != 0 && errno == EINPROGRESS) {
    pollfd p{fd, POLLOUT, 0};
    if (::poll(&p, 1, timeout_ms) == 1) {
      int so_error = 0;
      socklen_t len = sizeof(so_error);
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &so_error, &len);
      ok = so_error == 0 ? 0 : -1;
      if (so_error != 0) errno = so_error;
    } else {
      errno = ETIMEDOUT;
    }
  }
  return ok == 0;
}
}  // namespace

int ConnectSocket(const std::string& host, uint16_t port, int socktype, int timeout_ms,
                  const char* verb, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = socktype;
  addrinfo* results = nullptr;
  const std::string service = std::to_string(port);
  const int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &results);
  if (rc != 0) {
    *error = "cannot resolve " + host + ": " + ::gai_strerror(rc);
    return -1;
  }
  std::string why = "no address";
  int connected = -1;
  for (addrinfo* a = results; a != nullptr && connected < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    if (ConnectOne(fd, *a, timeout_ms)) {
      connected = fd;
    } else {
      why = std::strerror(errno);
      ::close(fd);
    }
  }
  ::freeaddrinfo(results);
  if (connected < 0) *error = std::string("cannot ") + verb + " to " + host + ":" + service + ": " + why;
  return connected;
}

}  // namespace posecast::client
