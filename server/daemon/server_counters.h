// The network side's counters (metrics): connections, messages, refusals, disconnect reasons.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

namespace posecast::daemon {

struct ServerCounters {
  std::atomic<uint64_t> accepted{0};
  std::atomic<uint64_t> refused_full{0};
  std::atomic<uint64_t> decode_errors{0};
  std::atomic<uint64_t> bytes_written{0};
  std::atomic<uint64_t> messages_received{0};
  std::atomic<uint64_t> control_requests{0};
  std::atomic<uint64_t> refused_control{0};
  std::atomic<uint64_t> reloads{0};
  std::mutex disconnect_mutex;
  std::map<std::string, uint64_t> disconnects;  // by reason

  void CountDisconnect(const std::string& reason) {
    std::lock_guard<std::mutex> lock(disconnect_mutex);
    ++disconnects[reason];
  }
};

}  // namespace posecast::daemon
