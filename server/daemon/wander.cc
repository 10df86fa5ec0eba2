#include "server/daemon/wander.h"

#include <algorithm>
#include <cmath>

namespace posecast::daemon {

namespace {
uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
}  // namespace

Wander BindWander(const graph::GraphDef& def, bool on, uint64_t seed) {
  Wander w;
  w.on = on;
  w.seed = seed;
  w.speed_param = def.FindParam("speed");
  w.wave_param = def.FindParam("wave");
  if (w.speed_param >= 0 &&
      def.params[static_cast<size_t>(w.speed_param)].signature.type != graph::ValueType::kFloat) {
    w.speed_param = -1;
  }
  if (w.wave_param >= 0 &&
      def.params[static_cast<size_t>(w.wave_param)].signature.type != graph::ValueType::kTrigger) {
    w.wave_param = -1;
  }
  return w;
}

WanderStep WanderAt(const Wander& w, const graph::GraphDef& def, int64_t tick, int tick_rate_hz) {
  WanderStep step;
  const int64_t rate = tick_rate_hz;
  if (w.speed_param >= 0) {
    // Every 3 s a new target speed: idle every fourth segment, else uniform over [0.5, max].
    const graph::ParamDef& p = def.params[static_cast<size_t>(w.speed_param)];
    const float lo = p.has_range ? p.min : 0.0f;
    const float hi = p.has_range ? p.max : 8.0f;
    const int64_t segment = 3 * rate;
    auto target = [&](int64_t s) -> float {
      if (s % 4 == 0) return lo;
      const double u =
          static_cast<double>(SplitMix64(w.seed * 1000003u + static_cast<uint64_t>(s)) >> 11) *
          (1.0 / 9007199254740992.0);
      return static_cast<float>(std::min<double>(hi, lo + 0.5 + u * (hi - lo - 0.5)));
    };
    const int64_t s = tick / segment;
    const float from = s > 0 ? target(s - 1) : lo;
    const float to = target(s);
    const float ramp =
        std::min(1.0f, static_cast<float>(tick % segment) / static_cast<float>(rate));
    const float smooth = ramp * ramp * (3.0f - 2.0f * ramp);
    step.set_speed = true;
    step.speed = from + (to - from) * smooth;
  }
  step.fire_wave =
      w.wave_param >= 0 && (tick + static_cast<int64_t>(w.seed % 1000)) % (7 * rate) == 0;
  return step;
}

anim::RootPlacement WanderSteer(const anim::RootPlacement& placement, double seconds) {
  const double x = placement.position.x, z = placement.position.z;
  if (x * x + z * z <= double{kWanderRadius} * kWanderRadius) return placement;
  // Facing for yaw y is R_y(y) * +Z = (sin y, 0, cos y); the origin lies along (-x, -z).
  constexpr double kPi = 3.14159265358979323846;
  const double error = std::remainder(std::atan2(-x, -z) - placement.yaw, 2.0 * kPi);
  constexpr double kOnCourse = 0.05;  // radians: heading back, no need to turn
  if (std::fabs(error) <= kOnCourse) return placement;
  const double step = std::min(std::fabs(error), kWanderTurnRate * seconds);
  anim::RootPlacement turned = placement;
  turned.yaw = std::remainder(placement.yaw + std::copysign(step, error), 2.0 * kPi);
  if (turned.yaw <= -kPi) turned.yaw += 2.0 * kPi;
  return turned;
}

}  // namespace posecast::daemon
