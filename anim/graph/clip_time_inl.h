// Template part of clip_time.h.
#pragma once

#include <cmath>

namespace posecast::graph {

template <class Emit>
int ForEachCrossing(LoopMode loop, double at, double from, double to, bool include_from, int limit,
                    Emit&& emit) {
  auto in_range = [&](double v) { return (v > from || (include_from && v == from)) && v <= to; };
  int emitted = 0, dropped = 0;
  auto offer = [&](double v) {
    if (!in_range(v)) return;
    if (emitted < limit) {
      emit(v);
      ++emitted;
    } else {
      ++dropped;
    }
  };
  if (!(to >= from)) return 0;
  if (loop == LoopMode::kOnce) {
    offer(at);
    return dropped;
  }
  const double period = loop == LoopMode::kRepeat ? 1.0 : 2.0;
  // Occurrences within one period, increasing: repeat has `at`; pingpong has `at` going up and
  // 2 - at coming back (one point when they coincide at 0 or 1).
  double first = at, second = -1.0;
  if (loop == LoopMode::kPingPong && at > 0.0 && at < 1.0) second = 2.0 - at;
  if (loop == LoopMode::kRepeat && at >= 1.0) first = 0.0;  // 1 and 0 are the same instant
  double n = std::floor((from - first) / period);
  for (int guard = 0; guard < 1000000; ++guard, n += 1.0) {
    const double base = n * period;
    if (base + first > to) break;
    offer(base + first);
    if (second >= 0.0) offer(base + second);
  }
  return dropped;
}

}  // namespace posecast::graph
