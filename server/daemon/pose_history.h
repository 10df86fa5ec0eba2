// Recent poses of one entity (joint world transforms, 3x4 column-major, palette order) for pose
// queries at a recent tick (lag compensation). Fixed capacity, written by the tick thread,
// read by the I/O thread; the mutex is held only for copies.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <span>
#include <vector>

#include <glm/glm.hpp>

namespace posecast::daemon {

class WorldHistory {
 public:
  WorldHistory(int joints, int capacity);
  // world_j = model * palette_j * bind_j for every joint.
  void Record(uint32_t tick, const glm::mat4& model, std::span<const glm::mat4> palette,
              std::span<const glm::mat4> binds);
  // Copies the pose of `tick` into out (joints entries); false when not held.
  bool Find(uint32_t tick, std::vector<std::array<float, 12>>& out) const;
  // Oldest and newest tick held; false when empty.
  bool Range(uint32_t* oldest, uint32_t* newest) const;
  int joints() const { return joints_; }
  int capacity() const { return capacity_; }

 private:
  int joints_, capacity_;
  mutable std::mutex mutex_;
  std::vector<uint32_t> ticks_;
  std::vector<std::array<float, 12>> poses_;
  int count_ = 0, head_ = 0;  // head_: next slot to write
};

}  // namespace posecast::daemon
