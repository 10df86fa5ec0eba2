// Fault-injecting network link for tests (the kernel here has no netem): one direction of a
// datagram path with loss, delay, jitter, reordering, duplication, corruption and outages,
// decided by a seeded generator on an injectable clock, so a run is reproducible from its seed.
// Used directly on simulated time (tests drive Send/Deliver with their own clock) and by
// UdpProxy (proxy.h) between real sockets on 127.0.0.1.
#pragma once

#include <cstdint>
#include <functional>
#include <queue>
#include <span>
#include <vector>

namespace posecast::netsim {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t NowNs() = 0;
};
class SteadyClock final : public Clock {
 public:
  int64_t NowNs() override;
};
class ManualClock final : public Clock {
 public:
  explicit ManualClock(int64_t start_ns = 0) : now_(start_ns) {}
  int64_t NowNs() override { return now_; }
  void Set(int64_t ns) { now_ = ns; }
  void Advance(int64_t ns) { now_ += ns; }

 private:
  int64_t now_;
};

struct Outage {
  int64_t start_ns = 0, end_ns = 0;  // datagrams entering in [start, end) are lost
};

struct LinkConfig {
  double loss = 0.0;         // probability a datagram is dropped
  double delay_ms = 0.0;     // base one-way delay
  double jitter_ms = 0.0;    // uniform extra delay in [-jitter, +jitter] (never below 0)
  double reorder = 0.0;      // probability a datagram is held back reorder_ms more
  double reorder_ms = 0.0;
  double duplicate = 0.0;    // probability a second copy is delivered (its own delay)
  double corrupt = 0.0;      // probability one to three random bytes are flipped
  std::vector<Outage> outages;
  uint64_t seed = 1;
};

struct LinkStats {
  uint64_t sent = 0, sent_bytes = 0;            // entered the link
  uint64_t delivered = 0, delivered_bytes = 0;  // left it
  uint64_t lost = 0, outage_lost = 0, duplicated = 0, corrupted = 0, reordered = 0;
};

class Link {
 public:
  explicit Link(LinkConfig config);
  // A datagram enters the link at now_ns.
  void Send(std::span<const uint8_t> datagram, int64_t now_ns);
  // Calls deliver(bytes, corrupted) for every datagram due at or before now_ns, in arrival order.
  void Deliver(int64_t now_ns, const std::function<void(std::span<const uint8_t>, bool)>& deliver);
  // Arrival time of the next datagram in flight, or -1.
  int64_t NextDeliveryNs() const;
  size_t in_flight() const { return queue_.size(); }
  const LinkStats& stats() const { return stats_; }
  LinkConfig& config() { return config_; }

 private:
  struct InFlight {
    int64_t at_ns = 0;
    uint64_t order = 0;
    bool corrupted = false;
    std::vector<uint8_t> bytes;
    bool operator>(const InFlight& o) const {
      return at_ns != o.at_ns ? at_ns > o.at_ns : order > o.order;
    }
  };
  double Uniform();  // [0, 1), platform independent
  uint64_t Next();
  int64_t DelayNs();

  LinkConfig config_;
  uint64_t state_;
  uint64_t order_ = 0;
  std::priority_queue<InFlight, std::vector<InFlight>, std::greater<InFlight>> queue_;
  LinkStats stats_;
};

}  // namespace posecast::netsim
