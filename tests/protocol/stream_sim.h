// Simulated compact/raw streaming of one entity to one client on simulated ticks, through the
// real stream code: the server side is a StreamSource (quantised each tick) and a StreamSender
// writing TCP PaletteFrame messages, the client side a StreamReceiver; only the "network" is
// simulated here (it delays, drops and reorders frames and acknowledgements). Used by the codec
// tests and the benchmark; measures all frame bytes received / (joints * frames received) and
// the max skinned-vertex error.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <random>
#include <vector>

#include "protocol/frame.h"
#include "protocol/messages.h"
#include "protocol/frame_sink.h"
#include "protocol/palette_codec.h"
#include "protocol/stream_receiver.h"
#include "protocol/stream_sender.h"

namespace posecast::protocol::testing {

struct StreamConfig {
  int ticks = 600;
  int downlink_ticks = 1;  // server -> client delay
  int uplink_ticks = 2;    // client -> server ack delay
  double loss = 0.0;       // probability a frame is dropped
  int reorder_jitter = 0;  // extra random delay 0..reorder_jitter ticks per frame
  uint32_t seed = 1;
  Encoding encoding = Encoding::kCompact;
  uint32_t first_tick = 1000;
};

struct StreamStats {
  size_t bytes_received = 0;
  int frames_sent = 0;
  int frames_received = 0;
  int frames_decoded = 0;
  int frames_missing_baseline = 0;
  int keyframes_sent = 0;
  int raw_fallbacks = 0;
  int other_errors = 0;
  double max_vertex_error = 0.0;  // in the units of the skin function's output
  double bytes_per_joint_per_tick(int joints) const {
    return frames_received == 0 ? 0.0
                                : static_cast<double>(bytes_received) /
                                      (static_cast<double>(joints) * frames_received);
  }
};

// pose(tick, palette, morph_weights): the server's exact palette for a tick. skin(palette,
// vertices): world positions of every skinned vertex for a palette (model matrix applied by the
// caller).
using PoseFunction =
    std::function<void(uint32_t, std::vector<glm::mat4>&, std::vector<float>& morph_weights)>;
using SkinFunction = std::function<void(const std::vector<glm::mat4>&, std::vector<glm::vec3>&)>;

inline StreamStats SimulateStream(const RigCodec& rig, const PoseFunction& pose,
                                  const SkinFunction& skin, const StreamConfig& cfg) {
  constexpr uint32_t kEntity = 7;
  const int n = rig.num_joints();
  StreamStats stats;
  std::mt19937 rng(cfg.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  StreamSource source(rig, kEntity);
  StreamSender sender;
  StreamReceiver receiver;
  receiver.Add(kEntity, rig);
  std::vector<glm::mat4> scratch(n), palette(n), exact(n);
  std::vector<float> morphs(static_cast<size_t>(rig.num_morph_weights), 0.0f);
  std::vector<glm::vec3> exact_vertices, decoded_vertices;

  struct InFlight {
    int arrive;
    std::vector<uint8_t> bytes;
  };
  std::vector<InFlight> downlink;
  struct AckInFlight {
    int arrive;
    uint32_t tick;
  };
  std::vector<AckInFlight> uplink;
  std::vector<uint8_t> buffer(1 << 16);

  const int end = cfg.ticks + cfg.downlink_ticks + cfg.reorder_jitter + cfg.uplink_ticks + 2;
  for (int step = 0; step < end; ++step) {
    const uint32_t tick = cfg.first_tick + static_cast<uint32_t>(step);
    // Acks arriving at the server this tick.
    for (auto it = uplink.begin(); it != uplink.end();) {
      if (it->arrive <= step) {
        sender.OnAck(it->tick);
        it = uplink.erase(it);
      } else {
        ++it;
      }
    }
    if (step < cfg.ticks) {
      pose(tick, palette, morphs);
      PoseInput in;
      in.tick = tick;
      in.palette = palette;
      in.morph_weights = morphs;
      source.Begin(in);
      if (cfg.encoding == Encoding::kCompact) source.Quantize(scratch);
      TcpFrameSink sink(buffer, tick);
      const SentAs sent = sender.Send(source, cfg.encoding, sink);
      const size_t total = sink.Finish();
      stats.keyframes_sent += sent == SentAs::kKeyframe ? 1 : 0;
      stats.raw_fallbacks += sent == SentAs::kRawFallback ? 1 : 0;
      if (sent != SentAs::kNothing && total > 0) {
        ++stats.frames_sent;
        if (uniform(rng) >= cfg.loss) {
          const int jitter =
              cfg.reorder_jitter > 0
                  ? static_cast<int>(rng() % static_cast<uint32_t>(cfg.reorder_jitter + 1))
                  : 0;
          downlink.push_back({step + cfg.downlink_ticks + jitter,
                              std::vector<uint8_t>(buffer.begin(), buffer.begin() + static_cast<long>(total))});
        }
      } else {
        ++stats.other_errors;
      }
    }
    // Frames arriving at the client this tick, in arrival order (reordering comes from jitter).
    std::stable_sort(downlink.begin(), downlink.end(),
                     [](const InFlight& x, const InFlight& y) { return x.arrive < y.arrive; });
    while (!downlink.empty() && downlink.front().arrive <= step) {
      InFlight f = std::move(downlink.front());
      downlink.erase(downlink.begin());
      ++stats.frames_received;
      stats.bytes_received += f.bytes.size();
      MessageView message;
      if (ReadMessage(f.bytes, message) != WireError::kNone) {
        ++stats.other_errors;
        continue;
      }
      StreamReceiver::FrameStats fs;
      const bool read = receiver.AcceptFrame(
          message.payload, f.bytes.size(),
          [&](const ReceivedPose& got) {
            ++stats.frames_decoded;
            pose(got.tick, exact, morphs);
            skin(exact, exact_vertices);
            skin(std::vector<glm::mat4>(got.palette.begin(), got.palette.end()), decoded_vertices);
            for (size_t v = 0; v < exact_vertices.size(); ++v) {
              stats.max_vertex_error = std::max(
                  stats.max_vertex_error,
                  static_cast<double>(glm::length(exact_vertices[v] - decoded_vertices[v])));
            }
          },
          &fs);
      if (!read || fs.blocks != 1) {
        ++stats.other_errors;
        continue;
      }
      if (fs.rejected > 0) {
        if (fs.last_error == WireError::kMissingBaseline) {
          ++stats.frames_missing_baseline;
        } else {
          ++stats.other_errors;
        }
      }
      for (const FrameAckEntry& ack : receiver.acks()) uplink.push_back({step + cfg.uplink_ticks, ack.tick});
    }
  }
  return stats;
}

}  // namespace posecast::protocol::testing
