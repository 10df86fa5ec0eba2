// Decoded frames of one entity by tick, and the render-time interpolation between them: each
// palette matrix (and the model matrix) is decomposed into translation, rotation and scale,
// translations and scales are lerped and rotations slerped, then recomposed. Holds the newest
// frame past the end (no extrapolation yet). Capacity fixed at construction.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

namespace posecast::client {

class JitterBuffer {
 public:
  JitterBuffer() = default;
  JitterBuffer(int joints, int morphs, int capacity);

  // Slot for the frame of `tick` (the oldest is overwritten); null when tick is older than
  // everything held in a full buffer or already held.
  struct Frame {
    uint32_t tick = 0;
    std::vector<glm::mat4> palette;
    glm::mat4 model{1.0f};
    std::vector<float> morphs;
  };
  Frame* Insert(uint32_t tick);
  void Clear();
  bool empty() const { return count_ == 0; }
  uint32_t newest_tick() const;
  uint32_t oldest_tick() const;
  const Frame* Find(uint32_t tick) const;

  // Palette at fractional server tick `tick`: interpolated between the held frames around it,
  // the oldest before them, the newest after them. False when empty.
  bool Sample(double tick, std::span<glm::mat4> palette, glm::mat4* model) const;

 private:
  std::vector<Frame> frames_;
  std::vector<uint8_t> used_;
  int count_ = 0;
};

// Interpolates two affine matrices (decomposed TRS, slerp on rotation); alpha in [0, 1].
glm::mat4 InterpolateAffine(const glm::mat4& a, const glm::mat4& b, float alpha);

}  // namespace posecast::client
