// A device source that plays a recording (ReplayTrack: *.hidrecord, *.events, *.usbtrace.txt)
// through the live path, paced by its timestamps: what `posecastd --hid-replay FILE` puts in
// the InputHub instead of the hardware backends. One device, path "replay:FILE"; the first
// report is due `lead_in_ms` after the hub opens it, report i at that instant plus
// (time_i - time_0). Recordings without times (*.usbtrace.txt) send one message every
// `untimed_interval_ms`. After the last report the device stays connected and silent (the pad
// holds its last state); with `loop` it starts over.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "server/input/device_source.h"
#include "server/input/replay_track.h"

namespace posecast::input {

struct ReplaySourceOptions {
  int lead_in_ms = 500;
  int untimed_interval_ms = 8;
  bool loop = false;
  // Called once per pass with the steady_clock time (ns) at which time_0 is due.
  std::function<void(int64_t t0_ns, size_t reports)> on_start;
};

std::unique_ptr<DeviceSource> MakeReplaySource(ReplayTrack track, std::string name,
                                               ReplaySourceOptions options);

}  // namespace posecast::input
