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

glm::mat4 ExtrapolateAffine(const glm::mat4& a, const glm::mat4& b, float alpha) {
  if (alpha <= 1.0f) return b;
  const Trs x = Decompose(a), y = Decompose(b);
  glm::quat qb = y.r;
  if (glm::dot(x.r, qb) < 0.0f) qb = -qb;
  // r = b * (a^-1 b)^(alpha - 1): keep turning at the same rate.
  const glm::quat step = glm::normalize(glm::inverse(x.r) * qb);
  const float angle = 2.0f * std::acos(std::clamp(step.w, -1.0f, 1.0f));
  glm::quat more{1.0f, 0.0f, 0.0f, 0.0f};
  const float s = std::sqrt(std::max(0.0f, 1.0f - step.w * step.w));
  if (s > 1e-6f) {
    const glm::vec3 axis = glm::vec3(step.x, step.y, step.z) / s;
    more = glm::angleAxis(angle * (alpha - 1.0f), axis);
  }
  const glm::quat r = glm::normalize(qb * more);
  const glm::vec3 t = x.t + (y.t - x.t) * alpha;
  const glm::vec3 sc = x.s + (y.s - x.s) * alpha;
  glm::mat4 out = glm::mat4_cast(r);
  out[0] *= sc[0];
  out[1] *= sc[1];
  out[2] *= sc[2];
  out[3] = glm::vec4(t, 1.0f);
  return out;
}

void PlayoutDelay::Observe(uint32_t tick, double arrival_tick) {
  const double lateness = arrival_tick - static_cast<double>(tick);
  if (samples_ == 0) {
    mean_ = lateness;
    deviation_ = 0.0;
  } else {
    // Gains 1/16 as RFC 3550's interarrival jitter; faster at the start to settle quickly.
    const double gain = samples_ < 16 ? 1.0 / (samples_ + 1) : 1.0 / 16.0;
    const double d = lateness - mean_;
    mean_ += gain * d;
    deviation_ += gain * (std::fabs(d) - deviation_);
  }
  ++samples_;
  if (samples_ <= 8) delay_ = target();  // settle at once on the first samples
}

double PlayoutDelay::target() const {
  if (samples_ == 0) return std::clamp(delay_, options_.min_ticks, options_.max_ticks);
  return std::clamp(mean_ + options_.k * deviation_ + options_.margin_ticks, options_.min_ticks,
                    options_.max_ticks);
}

double PlayoutDelay::Update(double now_tick) {
  const double elapsed = have_now_ ? std::max(0.0, now_tick - last_now_) : 0.0;
  last_now_ = now_tick;
  have_now_ = true;
  const double goal = target();
  const double step = options_.slew * elapsed;
  if (delay_ < goal) delay_ = std::min(goal, delay_ + step);
  else delay_ = std::max(goal, delay_ - step);
  return delay_;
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

bool JitterBuffer::Sample(double tick, std::span<glm::mat4> palette, glm::mat4* model,
                          SampleInfo* info) const {
  const Frame* before = nullptr;
  const Frame* after = nullptr;
  const Frame* newest = nullptr;
  const Frame* second = nullptr;  // the newest but one (extrapolation)
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (!used_[i]) continue;
    const Frame& f = frames_[i];
    if (static_cast<double>(f.tick) <= tick && (before == nullptr || f.tick > before->tick)) before = &f;
    if (static_cast<double>(f.tick) > tick && (after == nullptr || f.tick < after->tick)) after = &f;
    if (newest == nullptr || f.tick > newest->tick) {
      second = newest;
      newest = &f;
    } else if (second == nullptr || f.tick > second->tick) {
      second = &f;
    }
  }
  if (newest == nullptr) return false;
  SampleInfo out;
  out.newest_tick = newest->tick;
  const size_t n = std::min(palette.size(), newest->palette.size());
  auto copy = [&](const Frame& f) {
    for (size_t j = 0; j < n; ++j) palette[j] = f.palette[j];
    if (model != nullptr) *model = f.model;
  };
  if (before != nullptr && after != nullptr) {
    if (static_cast<int64_t>(after->tick) - static_cast<int64_t>(before->tick) > max_gap_ticks) {
      copy(*after);  // a hole (outage): show the fresh pose rather than blend across it
      out.mode = SampleMode::kResynced;
      out.effective_tick = after->tick;
    } else {
      const float alpha = static_cast<float>((tick - before->tick) /
                                             static_cast<double>(after->tick - before->tick));
      for (size_t j = 0; j < n; ++j) {
        palette[j] = InterpolateAffine(before->palette[j], after->palette[j], alpha);
      }
      if (model != nullptr) *model = InterpolateAffine(before->model, after->model, alpha);
      out.mode = alpha == 0.0f ? SampleMode::kExact : SampleMode::kInterpolated;
      out.effective_tick = tick;
    }
  } else if (before == nullptr) {
    copy(*after);  // older than everything held
    out.mode = SampleMode::kHeld;
    out.effective_tick = after->tick;
  } else if (static_cast<double>(before->tick) == tick) {
    copy(*before);
    out.mode = SampleMode::kExact;
    out.effective_tick = tick;
  } else {
    // Past the newest frame: extrapolate briefly from the two newest, then hold.
    const double late = std::min(tick - static_cast<double>(newest->tick),
                                 static_cast<double>(max_extrapolation_ticks));
    const int64_t gap = second != nullptr ? static_cast<int64_t>(newest->tick) - second->tick : 0;
    if (second != nullptr && gap > 0 && gap <= max_gap_ticks && late > 0.0) {
      const float alpha = static_cast<float>(1.0 + late / static_cast<double>(gap));
      for (size_t j = 0; j < n; ++j) {
        palette[j] = ExtrapolateAffine(second->palette[j], newest->palette[j], alpha);
      }
      if (model != nullptr) *model = ExtrapolateAffine(second->model, newest->model, alpha);
      out.mode = SampleMode::kExtrapolated;
      out.effective_tick = newest->tick + late;
    } else {
      copy(*newest);
      out.mode = SampleMode::kHeld;
      out.effective_tick = newest->tick;
    }
  }
  if (info != nullptr) *info = out;
  return true;
}

}  // namespace posecast::client
