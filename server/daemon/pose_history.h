// Recent poses of one entity for pose queries at a past tick (lag compensation; next, hit
// queries), every entity, every tick, for the window [limits] history_ticks: the ticks in
// (newest - capacity, newest].
//
// Encoding (per tick): the entity's model matrix exactly (12 floats) and its palette quantised
// as block floating point, each element an int16 times a power of two shared by the tick's pose,
// one exponent for the palette's 3x3 parts and one for its translations. Recording is two passes
// over the palette with no matrix product (a few ns per joint: tests/bench/pose_history_bench.cc).
// A query rebuilds world_j = model * palette'_j * bind_j (PoseAnswer.joint_world).
//
// Bytes: 24 per joint per tick plus 64 per tick (sequence, tick and exponents, model matrix):
// capacity * (64 + 24 * joints) per entity. Fox (24 joints) at history_ticks = 120: 76,800 bytes
// (floats took 48 per joint: 138,240).
//
// Error bound: every stored palette element is within e = 2^-15 * (1 + 2^-15) * m of the exact
// one, m the largest magnitude among the tick's 3x3 elements (resp. translations) of all joints;
// so, with d_l and d_t those bounds and M the model's 3x3 part, an answer differs from the exact
// world_j by at most |M| * (3 d_l |t(bind_j)| + sqrt(3) d_t) in translation and
// |M| * 3 d_l * |bind_j's 3x3| in its 3x3 part (spectral norms), plus float rounding of the
// products. ErrorBound() states it per joint.
//
// Determinism: only IEEE basic operations, power-of-two scales (exact) and round-to-nearest-even,
// so the same inputs give the same bytes and the same answers on any machine.
//
// Threads: one writer (the worker that evaluated the entity this tick) and any number of readers
// (I/O threads). Each slot is a seqlock: the writer never waits; a reader that sees a slot change
// under it tries again, and reports the tick unavailable after a few changes. Nothing allocates
// after construction except the answer a reader fills.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <span>
#include <vector>

namespace posecast::daemon {

class WorldHistory {
 public:
  // binds: the rig's bind matrices (inverse of the inverse binds), palette order.
  WorldHistory(std::span<const glm::mat4> binds, int capacity);
  // The pose of `tick`: model = placement * world(mesh), palette as the runtime produced it.
  // A pose that is not finite is recorded as unavailable.
  void Record(uint32_t tick, const glm::mat4& model, std::span<const glm::mat4> palette);
  // The world transforms of `tick` (3x4 column-major, palette order) into out; false when the
  // tick is not held (outside the window, not recorded, not finite, or rewritten meanwhile).
  bool Find(uint32_t tick, std::vector<std::array<float, 12>>& out) const;
  // The stored (quantised) palette and the model matrix of `tick`.
  bool FindPalette(uint32_t tick, std::vector<glm::mat4>& palette, glm::mat4& model) const;
  // Per joint, the bound above for the pose as recorded at `tick`: translation and 3x3 error.
  struct Bound {
    float translation = 0.0f;
    float linear = 0.0f;
  };
  bool ErrorBound(uint32_t tick, std::vector<Bound>& out) const;
  // Oldest and newest tick held; false when empty.
  bool Range(uint32_t* oldest, uint32_t* newest) const;
  int joints() const { return joints_; }
  int capacity() const { return capacity_; }
  size_t bytes() const { return words_.size() * sizeof(uint64_t); }

 private:
  // Slot layout in 64-bit words: [0] sequence (odd while written), [1] tick | valid << 32 |
  // linear exponent << 40 | translation exponent << 48, [2..7] model (12 floats), then 3 words
  // (12 int16: the 3x3 by columns, then the translation) per joint.
  static constexpr size_t kHeaderWords = 8;
  struct Decoded {
    uint32_t tick = 0;
    int linear_exponent = 0, translation_exponent = 0;
    glm::mat4 model{1.0f};
  };
  size_t SlotBase(uint32_t tick) const {
    return (tick % static_cast<uint32_t>(capacity_)) * stride_;
  }
  // Copies the slot of `tick` consistently into `words`; false when it does not hold `tick`.
  bool Read(uint32_t tick, std::vector<uint64_t>& words, Decoded& header) const;

  int joints_, capacity_;
  size_t stride_;
  std::vector<glm::mat4> binds_;
  std::unique_ptr<std::atomic<uint64_t>[]> words_storage_;
  std::span<std::atomic<uint64_t>> words_;
  std::atomic<uint32_t> newest_{0};
  std::atomic<bool> any_{false};
};

}  // namespace posecast::daemon
