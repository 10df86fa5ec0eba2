// VMC in: posecast as a Marionette, the logic without sockets or threads (vmc_link.h runs it).
//   MarionetteDecoder  (receiver side) datagram + source address + receive time -> the latest
//                      value of every bone, the root and every morph weight (MarionetteInput).
//   MarionetteDriver   (tick side) MarionetteInput + the tick's time -> joint overrides and
//                      morph weights, through a sink, only when they change.
// Rules: plain messages and bundles alike, no /VMC/Ext/OK needed first; Root/Pos and Bone/Pos
// rotations, the root's and the Hips' positions (others are ignored); Blend/Val values take
// effect at the next Blend/Apply, matched to morph targets by name (exact, else ignoring case).
// Unknown bone and blend names are warned about once each. A bone, or morph weight, holds its
// last value `hold` after its last message (2 s), then fades back to the graph (the rest
// weight) over `fade` (0.5 s). Datagrams from sources the filter refuses change nothing.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "server/vmc/humanoid_rig.h"
#include "server/vmc/source_filter.h"

namespace posecast::vmc {

struct MarionetteInput {
  NormalizedPose pose;  // glTF frame; present = received at least once
  std::array<int64_t, kHumanBoneCount> received_ns{};
  bool root_received = false;
  std::vector<float> morphs;               // committed values (at Blend/Apply)
  std::vector<int64_t> morph_received_ns;  // 0: never
  int64_t newest_ns = 0;                   // newest receive time of a value that changed something
  uint64_t datagrams = 0;
};

struct DecoderCounters {
  uint64_t datagrams = 0, refused = 0, malformed = 0, messages = 0, ignored = 0;
  uint64_t unknown_bones = 0, unknown_blends = 0;
};

class MarionetteDecoder {
 public:
  // `morph_names[i]` is the VMC blend name of morph weight i ("" for none). `warn` gets one line
  // per unknown name (the first 64 names).
  MarionetteDecoder(std::vector<std::string> morph_names, SourceFilter filter,
                    std::function<void(const std::string&)> warn);
  MarionetteInput MakeInput() const;  // sized for the morphs
  // True when the datagram was accepted (its source allowed); `state` then holds its values.
  bool Receive(std::span<const uint8_t> datagram, const SourceAddress& from, int64_t now_ns,
               MarionetteInput& state);
  const DecoderCounters& counters() const { return counters_; }

 private:
  int FindMorph(std::string_view name) const;
  void WarnOnce(std::string_view kind, std::string_view name, uint64_t& counter);
  std::vector<std::string> morph_names_;
  SourceFilter filter_;
  std::function<void(const std::string&)> warn_;
  std::vector<float> staged_;
  std::vector<uint8_t> staged_set_;
  std::set<std::string, std::less<>> warned_;
  DecoderCounters counters_;
};

// What the driver changes on the entity (the daemon applies it to the graph instance and
// records it in takes).
class MarionetteSink {
 public:
  virtual ~MarionetteSink() = default;
  virtual void SetOverride(int slot, const graph::JointOverride& o) = 0;
  virtual void ClearOverride(int slot) = 0;
  virtual void SetMorph(int index, float weight) = 0;
};

struct MarionetteOptions {
  float weight = 1.0f;
  std::array<float, kHumanBoneCount> mask{};  // per bone, 0..1 (MaskAll: every bone 1)
  int64_t hold_ns = 2'000'000'000;
  int64_t fade_ns = 500'000'000;
  static std::array<float, kHumanBoneCount> MaskAll() {
    std::array<float, kHumanBoneCount> m;
    m.fill(1.0f);
    return m;
  }
};

class MarionetteDriver {
 public:
  MarionetteDriver(const HumanoidRig& rig, MarionetteOptions options,
                   std::vector<float> rest_morphs);
  // The input as of `now_ns`; only changes reach the sink. Returns the newest receive time this
  // call applied for the first time (0: none). No allocation.
  int64_t Apply(const MarionetteInput& in, int64_t now_ns, MarionetteSink& sink);
  // Clears every override this driver set (the entity goes back to its graph).
  void Release(MarionetteSink& sink);

 private:
  float Fade(int64_t received_ns, int64_t now_ns) const;
  const HumanoidRig* rig_;
  MarionetteOptions options_;
  std::vector<float> rest_morphs_;
  std::array<graph::JointOverride, kHumanBoneCount> target_{};
  std::array<glm::quat, kHumanBoneCount> world_{};
  std::array<graph::JointOverride, kHumanBoneCount> applied_{};
  std::array<bool, kHumanBoneCount> active_{};
  std::vector<float> applied_morphs_;
  int64_t last_newest_ns_ = 0;
};

}  // namespace posecast::vmc
