// Simulated compact/raw streaming of one entity to one client on simulated ticks: the server
// quantises each tick, codes against the newest acknowledged baselines, the "network" delays,
// drops and reorders frames, the client decodes only against poses it holds and acknowledges
// what it decoded. Used by the codec tests and the benchmark; measures what the issue defines:
// all frame bytes received / (joints * frames received), and the max skinned-vertex error.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <random>
#include <vector>

#include "protocol/frame.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"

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
  const int n = rig.num_joints();
  StreamStats stats;
  std::mt19937 rng(cfg.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  // Server state.
  PoseHistory server_history(rig, 64);
  BaselineTracker tracker;
  std::vector<glm::mat4> scratch(n), palette(n);
  QuantizedPose previous, quantized;
  previous.Resize(rig);
  quantized.Resize(rig);
  bool have_previous = false;
  std::vector<float> morphs(static_cast<size_t>(rig.num_morph_weights), 0.0f);
  std::vector<float> decoded_morphs(morphs.size(), 0.0f);

  // Client state.
  PoseHistory client_history(rig, BaselineTracker::kWindow);
  QuantizedPose staging;
  staging.Resize(rig);
  std::vector<glm::mat4> decoded(n), client_scratch(n);
  std::vector<glm::vec3> exact_vertices, decoded_vertices;

  struct InFlight {
    int arrive;
    uint32_t tick;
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
        tracker.OnAck(it->tick);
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
      FrameBuilder frame(std::span<uint8_t>(buffer).subspan(5), tick);
      size_t written = 0;
      WireError err = WireError::kNotRepresentable;
      bool usable = false;
      if (cfg.encoding == Encoding::kCompact) {
        err = QuantizePose(rig, in, have_previous ? &previous : nullptr, scratch, quantized);
        if (err == WireError::kNone) {
          QuantizedPose* slot = server_history.Insert(tick);
          *slot = quantized;
          previous = *slot;
          have_previous = true;
          uint32_t a = 0, b = 0;
          bool has_b = false;
          Baselines base;
          if (tracker.Newest(a, has_b, b)) {
            base.a = server_history.Find(a);
            base.b = has_b && base.a != nullptr ? server_history.Find(b) : nullptr;
          }
          if (base.a == nullptr) ++stats.keyframes_sent;
          err = WriteCompactBlock(rig, 7, *slot, base, {}, frame.remaining(), written);
          usable = err == WireError::kNone;
        }
      }
      if (err != WireError::kNone) {
        if (cfg.encoding == Encoding::kCompact) ++stats.raw_fallbacks;
        err = WriteRawBlock(rig, 7, in, {}, frame.remaining(), written);
      }
      if (err == WireError::kNone && frame.Commit(written)) {
        const size_t body = frame.Finish();
        const size_t total = WriteMessageHeader(MessageType::kPaletteFrame, body, buffer);
        tracker.OnSent(tick, usable);
        ++stats.frames_sent;
        if (uniform(rng) >= cfg.loss) {
          const int jitter =
              cfg.reorder_jitter > 0
                  ? static_cast<int>(rng() % static_cast<uint32_t>(cfg.reorder_jitter + 1))
                  : 0;
          downlink.push_back(
              {step + cfg.downlink_ticks + jitter, tick,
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
      FrameView view;
      BlockHeader h;
      if (ReadMessage(f.bytes, message) != WireError::kNone ||
          ReadFrame(message.payload, view) != WireError::kNone || view.block_count != 1) {
        ++stats.other_errors;
        continue;
      }
      ByteReader br(view.blocks);
      ReadBlockHeader(br, h);
      glm::mat4 model(1.0f);
      if (h.encoding == Encoding::kRaw) {
        if (DecodeRawBlock(rig, h, decoded, model, decoded_morphs) != WireError::kNone) {
          ++stats.other_errors;
          continue;
        }
      } else {
        Baselines base;
        if (h.baseline_count >= 1) base.a = client_history.Find(view.tick - h.age_a);
        if (h.baseline_count >= 2) base.b = client_history.Find(view.tick - h.age_a - h.gap_b);
        const WireError err = DecodeCompactBlock(rig, h, view.tick, base, staging);
        if (err == WireError::kMissingBaseline) {
          ++stats.frames_missing_baseline;
          continue;
        }
        if (err != WireError::kNone) {
          ++stats.other_errors;
          continue;
        }
        if (!ReconstructPalette(rig, staging, decoded, client_scratch)) {
          ++stats.other_errors;
          continue;
        }
        QuantizedPose* slot = client_history.Insert(view.tick);
        if (slot == nullptr) continue;  // older than everything held: stale, not acknowledged
        *slot = staging;
      }
      ++stats.frames_decoded;
      uplink.push_back({step + cfg.uplink_ticks, view.tick});
      pose(view.tick, palette, morphs);
      skin(palette, exact_vertices);
      skin(decoded, decoded_vertices);
      for (size_t v = 0; v < exact_vertices.size(); ++v) {
        stats.max_vertex_error =
            std::max(stats.max_vertex_error,
                     static_cast<double>(glm::length(exact_vertices[v] - decoded_vertices[v])));
      }
    }
  }
  return stats;
}

}  // namespace posecast::protocol::testing
