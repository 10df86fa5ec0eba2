#include "anim/graph/clip_time.h"

#include <algorithm>
#include <cmath>

namespace posecast::graph {

double PhaseToClipCycles(const ClipDef& clip, bool marker_sync, double phase) {
  if (!marker_sync || clip.sync_markers.empty()) return phase;
  const auto& m = clip.sync_markers;
  const int k = static_cast<int>(m.size());
  const double cycle = std::floor(phase);
  const double s = (phase - cycle) * k;
  const int j = std::min(k - 1, static_cast<int>(std::floor(s)));
  const double frac = s - j;
  const double a = m[j];
  const double b = j + 1 < k ? m[j + 1] : m[0] + 1.0;
  return cycle + a + frac * (b - a);
}

double ClipCyclesToPhase(const ClipDef& clip, bool marker_sync, double cycles) {
  if (!marker_sync || clip.sync_markers.empty()) return cycles;
  const auto& m = clip.sync_markers;
  const int k = static_cast<int>(m.size());
  const double cycle = std::floor(cycles - m[0]);
  const double local = cycles - cycle;  // in [m0, m0 + 1)
  int j = k - 1;
  while (j > 0 && local < m[j]) --j;
  const double a = m[j];
  const double b = j + 1 < k ? m[j + 1] : m[0] + 1.0;
  const double frac = std::clamp((local - a) / (b - a), 0.0, 1.0);
  return cycle + (j + frac) / k;
}

double WrapNormalized(LoopMode loop, double cycles) {
  switch (loop) {
    case LoopMode::kOnce:
      return std::clamp(cycles, 0.0, 1.0);
    case LoopMode::kRepeat:
      return cycles - std::floor(cycles);
    case LoopMode::kPingPong: {
      const double g = cycles - 2.0 * std::floor(cycles * 0.5);
      return g <= 1.0 ? g : 2.0 - g;
    }
  }
  return 0.0;
}

}  // namespace posecast::graph
