// A fault-injecting UDP proxy on 127.0.0.1: clients send to front_port(); datagrams go to the
// target through the `up` link and answers come back through the `down` link (link.h). One
// client address at a time (the latest source seen on the front socket). Runs its own thread.
// With forward_tcp it also accepts TCP on the same port number and pipes each connection to the
// target's TCP port unchanged, like a port map or load balancer forwarding both protocols on
// one port (`docker run -p P:7430/tcp -p P:7430/udp`); only the UDP side is faulty.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "netsim/link.h"

namespace posecast::netsim {

class UdpProxy {
 public:
  UdpProxy(uint16_t target_port, LinkConfig up, LinkConfig down, Clock* clock = nullptr,
           bool forward_tcp = false);
  ~UdpProxy();
  // Binds 127.0.0.1:0 and starts the thread. False with *error.
  bool Start(std::string* error);
  // Sends to another target port from now on (a proxy started before its target).
  bool Retarget(uint16_t target_port, std::string* error);
  void Stop();
  uint16_t front_port() const { return front_port_; }
  // Both directions lose everything that enters them for the next duration_ns.
  void StartOutage(int64_t duration_ns);
  LinkStats up_stats();
  LinkStats down_stats();

 private:
  void Run();
  void RunTcp();

  uint16_t target_port_;
  bool forward_tcp_ = false;
  int listen_fd_ = -1;
  std::thread tcp_thread_;
  Clock* clock_;
  SteadyClock steady_;
  std::mutex mutex_;
  Link up_, down_;
  int front_fd_ = -1, back_fd_ = -1;
  uint16_t front_port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace posecast::netsim
