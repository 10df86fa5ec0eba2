#include "server/daemon/pose_history.h"

namespace posecast::daemon {

WorldHistory::WorldHistory(int joints, int capacity)
    : joints_(joints),
      capacity_(capacity < 1 ? 1 : capacity),
      ticks_(static_cast<size_t>(capacity_)),
      poses_(static_cast<size_t>(capacity_) * static_cast<size_t>(joints)) {}

void WorldHistory::Record(uint32_t tick, const glm::mat4& model,
                          std::span<const glm::mat4> palette, std::span<const glm::mat4> binds) {
  std::array<float, 12> scratch;
  std::lock_guard<std::mutex> lock(mutex_);
  const size_t base = static_cast<size_t>(head_) * static_cast<size_t>(joints_);
  for (int j = 0; j < joints_ && j < static_cast<int>(palette.size()) &&
                  j < static_cast<int>(binds.size());
       ++j) {
    const glm::mat4 w = model * palette[static_cast<size_t>(j)] * binds[static_cast<size_t>(j)];
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) scratch[static_cast<size_t>(c * 3 + r)] = w[c][r];
    }
    poses_[base + static_cast<size_t>(j)] = scratch;
  }
  ticks_[static_cast<size_t>(head_)] = tick;
  head_ = (head_ + 1) % capacity_;
  if (count_ < capacity_) ++count_;
}

bool WorldHistory::Find(uint32_t tick, std::vector<std::array<float, 12>>& out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (int k = 0; k < count_; ++k) {
    const int slot = (head_ - 1 - k + capacity_) % capacity_;
    if (ticks_[static_cast<size_t>(slot)] != tick) continue;
    const size_t base = static_cast<size_t>(slot) * static_cast<size_t>(joints_);
    out.assign(poses_.begin() + static_cast<long>(base),
               poses_.begin() + static_cast<long>(base + static_cast<size_t>(joints_)));
    return true;
  }
  return false;
}

bool WorldHistory::Range(uint32_t* oldest, uint32_t* newest) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == 0) return false;
  *newest = ticks_[static_cast<size_t>((head_ - 1 + capacity_) % capacity_)];
  *oldest = ticks_[static_cast<size_t>((head_ - count_ + capacity_) % capacity_)];
  return true;
}

}  // namespace posecast::daemon
