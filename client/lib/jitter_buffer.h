// Decoded frames of one entity by tick, and the render-time interpolation between them: each
// palette matrix (and the model matrix) is decomposed into translation, rotation and scale,
// translations and scales are lerped and rotations slerped, then recomposed. Past the newest
// frame it extrapolates from the last two for at most max_extrapolation_ticks, then holds.
// Across a hole longer than max_gap_ticks (an outage) it does not interpolate: it shows the
// newer frame (resynchronised). Capacity fixed at construction.
//
// PlayoutDelay picks how far behind the server's clock to render: it tracks each frame's
// lateness (arrival minus its tick, in ticks) with RFC 3550-style smoothed mean and deviation,
// targets mean + k * deviation (bounded), and moves toward it at no more than `slew` ticks per
// tick of real time so playback speed changes by at most that fraction.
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

  // How a sample was produced (for tests and stats).
  enum class SampleMode : uint8_t { kExact, kInterpolated, kExtrapolated, kHeld, kResynced };
  struct SampleInfo {
    SampleMode mode = SampleMode::kHeld;
    double effective_tick = 0.0;  // the server tick the shown pose stands for
    uint32_t newest_tick = 0;     // newest frame held
  };
  int max_extrapolation_ticks = 3;
  int max_gap_ticks = 8;

  // Palette at fractional server tick `tick`: interpolated between the held frames around it,
  // extrapolated (briefly) or held past the newest, the oldest before them. False when empty.
  bool Sample(double tick, std::span<glm::mat4> palette, glm::mat4* model,
              SampleInfo* info = nullptr) const;

 private:
  std::vector<Frame> frames_;
  std::vector<uint8_t> used_;
  int count_ = 0;
};

// Interpolates two affine matrices (decomposed TRS, slerp on rotation); alpha in [0, 1].
glm::mat4 InterpolateAffine(const glm::mat4& a, const glm::mat4& b, float alpha);
// Continues the motion from a to b past b: alpha >= 1 (1 gives b).
glm::mat4 ExtrapolateAffine(const glm::mat4& a, const glm::mat4& b, float alpha);

class PlayoutDelay {
 public:
  struct Options {
    double k = 3.0;             // deviations of margin
    double min_ticks = 1.0;
    double max_ticks = 30.0;
    double slew = 0.1;          // delay change per tick of real time (playback speed ±10%)
    double margin_ticks = 0.5;  // on top of mean + k * deviation
  };
  PlayoutDelay() = default;
  explicit PlayoutDelay(Options options) : options_(options) {}
  // A frame of `tick` arrived when the server clock stood at `arrival_tick` (fractional).
  void Observe(uint32_t tick, double arrival_tick);
  // Advances the delay toward its target over the real time since the last call; returns it.
  double Update(double now_tick);
  double delay() const { return delay_; }
  double target() const;
  double mean() const { return mean_; }
  double deviation() const { return deviation_; }
  int samples() const { return samples_; }
  void Reset() { *this = PlayoutDelay(options_); }

 private:
  Options options_;
  double mean_ = 0.0, deviation_ = 0.0;
  int samples_ = 0;
  double delay_ = 2.0;
  double last_now_ = 0.0;
  bool have_now_ = false;
};

}  // namespace posecast::client
