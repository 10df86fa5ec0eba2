#include "client/lib/jitter_buffer.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/quaternion.hpp>

namespace posecast::client {

namespace {
struct Trs {
  glm::vec3 t{0.0f}, s{1.0f};
  glm::quat r{1.0f, 0.0f, 0.0f, 0.0f};
};
Trs Decompose(const glm::mat4& m) {
  Trs out;
  out.t = glm::vec3(m[3]);
  glm::mat3 basis(m);
  for (int c = 0; c < 3; ++c) {
    out.s[c] = glm::length(basis[c]);
    if (out.s[c] > 0.0f) basis[c] /= out.s[c];
  }
  if (glm::determinant(basis) < 0.0f) {  // reflection: carry it in one scale axis
    out.s[0] = -out.s[0];
    basis[0] = -basis[0];
  }
  out.r = glm::normalize(glm::quat_cast(basis));
  return out;
}
}  // namespace

glm::mat4 InterpolateAffine(const glm::mat4& a, const glm::mat4& b, float alpha) {
  if (alpha <= 0.0f) return a;
  if (alpha >= 1.0f) return b;
  const Trs x = Decompose(a), y = Decompose(b);
  glm::quat qb = y.r;
  if (glm::dot(x.r, qb) < 0.0f) qb = -qb;  // shortest arc
  const glm::quat r = glm::slerp(x.r, qb, alpha);
  const glm::vec3 t = glm::mix(x.t, y.t, alpha);
  const glm::vec3 s = glm::mix(x.s, y.s, alpha);
  glm::mat4 out = glm::mat4_cast(r);
  out[0] *= s[0];
  out[1] *= s[1];
  out[2] *= s[2];
  out[3] = glm::vec4(t, 1.0f);
  return out;
}

JitterBuffer::JitterBuffer(int joints, int morphs, int capacity)
    : frames_(static_cast<size_t>(std::max(2, capacity))), used_(frames_.size(), 0) {
  for (Frame& f : frames_) {
    f.palette.resize(static_cast<size_t>(joints));
    f.morphs.resize(static_cast<size_t>(morphs));
  }
}

void JitterBuffer::Clear() {
  std::fill(used_.begin(), used_.end(), 0);
  count_ = 0;
}

JitterBuffer::Frame* JitterBuffer::Insert(uint32_t tick) {
  if (frames_.empty()) return nullptr;
  size_t oldest = frames_.size();
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (!used_[i]) {
      used_[i] = 1;
      ++count_;
      frames_[i].tick = tick;
      return &frames_[i];
    }
    if (frames_[i].tick == tick) return nullptr;
    if (oldest == frames_.size() || frames_[i].tick < frames_[oldest].tick) oldest = i;
  }
  if (tick < frames_[oldest].tick) return nullptr;
  frames_[oldest].tick = tick;
  return &frames_[oldest];
}

const JitterBuffer::Frame* JitterBuffer::Find(uint32_t tick) const {
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (used_[i] && frames_[i].tick == tick) return &frames_[i];
  }
  return nullptr;
}

uint32_t JitterBuffer::newest_tick() const {
  uint32_t t = 0;
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (used_[i]) t = std::max(t, frames_[i].tick);
  }
  return t;
}

uint32_t JitterBuffer::oldest_tick() const {
  uint32_t t = UINT32_MAX;
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (used_[i]) t = std::min(t, frames_[i].tick);
  }
  return t;
}

bool JitterBuffer::Sample(double tick, std::span<glm::mat4> palette, glm::mat4* model) const {
  const Frame* before = nullptr;
  const Frame* after = nullptr;
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (!used_[i]) continue;
    const Frame& f = frames_[i];
    if (static_cast<double>(f.tick) <= tick && (before == nullptr || f.tick > before->tick)) before = &f;
    if (static_cast<double>(f.tick) > tick && (after == nullptr || f.tick < after->tick)) after = &f;
  }
  if (before == nullptr && after == nullptr) return false;
  if (before == nullptr) before = after;
  if (after == nullptr) after = before;
  const float alpha =
      after->tick == before->tick
          ? 0.0f
          : static_cast<float>((tick - before->tick) / static_cast<double>(after->tick - before->tick));
  const size_t n = std::min(palette.size(), before->palette.size());
  for (size_t j = 0; j < n; ++j) {
    palette[j] = InterpolateAffine(before->palette[j], after->palette[j], alpha);
  }
  if (model != nullptr) *model = InterpolateAffine(before->model, after->model, alpha);
  return true;
}

}  // namespace posecast::client
