#include "netsim/link.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace posecast::netsim {

int64_t SteadyClock::NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Link::Link(LinkConfig config) : config_(std::move(config)), state_(config_.seed * 0x9E3779B97F4A7C15ull + 1) {}

uint64_t Link::Next() {  // SplitMix64: the same sequence everywhere
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Link::Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }

int64_t Link::DelayNs() {
  double ms = config_.delay_ms + (Uniform() * 2.0 - 1.0) * config_.jitter_ms;
  if (config_.reorder > 0.0 && Uniform() < config_.reorder) {
    ms += config_.reorder_ms;
    ++stats_.reordered;
  }
  return static_cast<int64_t>(std::max(0.0, ms) * 1e6);
}

void Link::Send(std::span<const uint8_t> datagram, int64_t now_ns) {
  ++stats_.sent;
  stats_.sent_bytes += datagram.size();
  for (const Outage& o : config_.outages) {
    if (now_ns >= o.start_ns && now_ns < o.end_ns) {
      ++stats_.outage_lost;
      return;
    }
  }
  // Draw every decision, used or not, so one knob does not shift the others' sequence.
  const bool lose = Uniform() < config_.loss;
  const bool dup = Uniform() < config_.duplicate;
  const bool corrupt = Uniform() < config_.corrupt;
  if (lose) {
    ++stats_.lost;
    return;
  }
  for (int copy = 0; copy < (dup ? 2 : 1); ++copy) {
    InFlight f;
    f.at_ns = now_ns + DelayNs();
    f.order = order_++;
    f.bytes.assign(datagram.begin(), datagram.end());
    if (corrupt && copy == 0 && !f.bytes.empty()) {
      const int flips = 1 + static_cast<int>(Next() % 3);
      for (int k = 0; k < flips; ++k) {
        f.bytes[Next() % f.bytes.size()] ^= static_cast<uint8_t>(1u << (Next() % 8));
      }
      f.corrupted = true;
      ++stats_.corrupted;
    }
    if (copy == 1) ++stats_.duplicated;
    queue_.push(std::move(f));
  }
}

void Link::Deliver(int64_t now_ns,
                   const std::function<void(std::span<const uint8_t>, bool)>& deliver) {
  while (!queue_.empty() && queue_.top().at_ns <= now_ns) {
    InFlight f = queue_.top();
    queue_.pop();
    ++stats_.delivered;
    stats_.delivered_bytes += f.bytes.size();
    deliver(f.bytes, f.corrupted);
  }
}

int64_t Link::NextDeliveryNs() const { return queue_.empty() ? -1 : queue_.top().at_ns; }

}  // namespace posecast::netsim
