// posecast-netsim: a fault-injecting UDP proxy on 127.0.0.1 for trying clients by hand, e.g.
//   posecast-netsim --target 7430 --loss 0.1 --delay-ms 50 --jitter-ms 30 --seconds 60 &
//   posecast watch 127.0.0.1:7430 --udp-port <printed port>
// With --tcp 1 it also forwards TCP on the same port (faultless), as a port map would:
//   posecast watch 127.0.0.1:<printed port>
// Each direction gets the same settings (and its own seed).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "netsim/proxy.h"

int main(int argc, char** argv) {
  posecast::netsim::LinkConfig link;
  int target = 0;
  double seconds = 60.0;
  bool tcp = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const double v = std::strtod(argv[i + 1], nullptr);
    if (flag == "--target") target = static_cast<int>(v);
    else if (flag == "--loss") link.loss = v;
    else if (flag == "--delay-ms") link.delay_ms = v;
    else if (flag == "--jitter-ms") link.jitter_ms = v;
    else if (flag == "--reorder") link.reorder = v;
    else if (flag == "--reorder-ms") link.reorder_ms = v;
    else if (flag == "--duplicate") link.duplicate = v;
    else if (flag == "--corrupt") link.corrupt = v;
    else if (flag == "--seed") link.seed = static_cast<uint64_t>(v);
    else if (flag == "--seconds") seconds = v;
    else if (flag == "--tcp") tcp = v != 0.0;
    else {
      std::fprintf(stderr, "posecast-netsim: unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (target <= 0 || target > 65535) {
    std::fprintf(stderr,
                 "usage: posecast-netsim --target PORT [--loss P] [--delay-ms MS] [--jitter-ms MS] "
                 "[--reorder P --reorder-ms MS] [--duplicate P] [--corrupt P] [--seed N] [--seconds S] [--tcp 1]\n");
    return 2;
  }
  posecast::netsim::LinkConfig down = link;
  down.seed = link.seed + 1;
  posecast::netsim::UdpProxy proxy(static_cast<uint16_t>(target), link, down, nullptr, tcp);
  std::string error;
  if (!proxy.Start(&error)) {
    std::fprintf(stderr, "posecast-netsim: %s\n", error.c_str());
    return 1;
  }
  std::printf("posecast-netsim: proxy on 127.0.0.1:%u -> 127.0.0.1:%d (%s)\n", proxy.front_port(), target,
              tcp ? "udp with faults, tcp forwarded" : "udp");
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const auto up = proxy.up_stats(), dn = proxy.down_stats();
  std::printf("up: %llu sent, %llu delivered, %llu lost; down: %llu sent, %llu delivered, %llu lost\n",
              (unsigned long long)up.sent, (unsigned long long)up.delivered, (unsigned long long)up.lost,
              (unsigned long long)dn.sent, (unsigned long long)dn.delivered, (unsigned long long)dn.lost);
  return 0;
}
