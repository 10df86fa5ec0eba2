#include "server/vmc/marionette.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "server/vmc/osc_codec.h"
#include "server/vmc/unity_frame.h"

namespace posecast::vmc {
namespace {

constexpr size_t kMaxWarnedNames = 64;
constexpr float kMaxPosition = 1e4f;  // metres; anything further is not a pose

bool Finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// A usable rotation (normalised), or false for a zero or non-finite quaternion.
bool UnitRotation(const glm::quat& q, glm::quat* out) {
  const float len2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
  if (!std::isfinite(len2) || len2 < 1e-12f) return false;
  *out = q * (1.0f / std::sqrt(len2));
  return true;
}

bool SameOverride(const graph::JointOverride& a, const graph::JointOverride& b) {
  return a.rotation == b.rotation && a.translation == b.translation &&
         a.has_translation == b.has_translation && a.model_space == b.model_space &&
         a.weight == b.weight;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

}  // namespace

MarionetteDecoder::MarionetteDecoder(std::vector<std::string> morph_names, SourceFilter filter,
                                     std::function<void(const std::string&)> warn)
    : morph_names_(std::move(morph_names)),
      filter_(std::move(filter)),
      warn_(std::move(warn)),
      staged_(morph_names_.size(), 0.0f),
      staged_set_(morph_names_.size(), 0) {}

MarionetteInput MarionetteDecoder::MakeInput() const {
  MarionetteInput in;
  in.morphs.assign(morph_names_.size(), 0.0f);
  in.morph_received_ns.assign(morph_names_.size(), 0);
  return in;
}

int MarionetteDecoder::FindMorph(std::string_view name) const {
  for (size_t i = 0; i < morph_names_.size(); ++i) {
    if (!morph_names_[i].empty() && morph_names_[i] == name) return static_cast<int>(i);
  }
  for (size_t i = 0; i < morph_names_.size(); ++i) {
    if (!morph_names_[i].empty() && EqualsIgnoreCase(morph_names_[i], name)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

void MarionetteDecoder::WarnOnce(std::string_view kind, std::string_view name, uint64_t& counter) {
  ++counter;
  if (warned_.size() >= kMaxWarnedNames) return;
  std::string key(kind);
  key += ':';
  key += name;
  if (!warned_.insert(key).second) return;
  std::string printable;
  for (char c : name) printable += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  if (warn_) warn_("unknown " + std::string(kind) + " '" + printable + "' ignored");
}

bool MarionetteDecoder::Receive(std::span<const uint8_t> datagram, const SourceAddress& from,
                                int64_t now_ns, MarionetteInput& state) {
  ++counters_.datagrams;
  if (!filter_.Allows(from)) {
    ++counters_.refused;
    return false;
  }
  ++state.datagrams;
  const ParseStats stats = ParseDatagram(datagram, [&](const VmcMessage& m) {
    switch (m.kind) {
      case VmcMessage::Kind::kBonePos:
      case VmcMessage::Kind::kRootPos: {
        glm::quat q;
        if (!UnitRotation(m.rotation, &q) || !Finite(m.position) ||
            glm::any(glm::greaterThan(glm::abs(m.position), glm::vec3(kMaxPosition)))) {
          ++counters_.ignored;
          return;
        }
        BonePose pose{UnityToGltf(q), UnityToGltf(m.position)};
        if (m.kind == VmcMessage::Kind::kRootPos) {
          state.pose.root = pose;
          state.root_received = true;
        } else {
          const int bone = FindHumanBone(m.name);
          if (bone < 0) {
            // Senders may send every enum value, LastBone included (the spec says so): no bone.
            if (m.name != "LastBone") WarnOnce("bone", m.name, counters_.unknown_bones);
            return;
          }
          state.pose.bones[static_cast<size_t>(bone)] = pose;
          state.pose.present[static_cast<size_t>(bone)] = true;
          state.received_ns[static_cast<size_t>(bone)] = now_ns;
        }
        state.newest_ns = now_ns;
        break;
      }
      case VmcMessage::Kind::kBlendVal: {
        const int i = FindMorph(m.name);
        if (i < 0) {
          WarnOnce("blend shape", m.name, counters_.unknown_blends);
          return;
        }
        if (!std::isfinite(m.value)) {
          ++counters_.ignored;
          return;
        }
        staged_[static_cast<size_t>(i)] = std::clamp(m.value, 0.0f, 1.0f);
        staged_set_[static_cast<size_t>(i)] = 1;
        break;
      }
      case VmcMessage::Kind::kBlendApply:
        for (size_t i = 0; i < staged_.size(); ++i) {
          if (staged_set_[i] == 0) continue;
          state.morphs[i] = staged_[i];
          state.morph_received_ns[i] = now_ns;
          staged_set_[i] = 0;
          state.newest_ns = now_ns;
        }
        break;
      case VmcMessage::Kind::kOk:
      case VmcMessage::Kind::kTime:
        break;  // not needed: bones are taken as they come
    }
  });
  counters_.messages += static_cast<uint64_t>(stats.messages);
  counters_.malformed += static_cast<uint64_t>(stats.malformed);
  counters_.ignored += static_cast<uint64_t>(stats.ignored);
  return true;
}

MarionetteDriver::MarionetteDriver(const HumanoidRig& rig, MarionetteOptions options,
                                   std::vector<float> rest_morphs)
    : rig_(&rig), options_(options), rest_morphs_(std::move(rest_morphs)) {
  options_.weight = std::isfinite(options_.weight) ? std::clamp(options_.weight, 0.0f, 1.0f) : 0.0f;
  applied_morphs_ = rest_morphs_;
}

float MarionetteDriver::Fade(int64_t received_ns, int64_t now_ns) const {
  const int64_t age = std::max<int64_t>(0, now_ns - received_ns);
  if (age <= options_.hold_ns) return 1.0f;
  if (options_.fade_ns <= 0 || age >= options_.hold_ns + options_.fade_ns) return 0.0f;
  return 1.0f - static_cast<float>(static_cast<double>(age - options_.hold_ns) /
                                   static_cast<double>(options_.fade_ns));
}

int64_t MarionetteDriver::Apply(const MarionetteInput& in, int64_t now_ns, MarionetteSink& sink) {
  rig_->Retarget(in.pose, target_, world_);
  const BoneMap& map = rig_->map();
  for (size_t b = 0; b < static_cast<size_t>(kHumanBoneCount); ++b) {
    const int slot = map.slot[b];
    if (slot < 0) continue;
    float w = 0.0f;
    if (in.pose.present[b]) {
      w = options_.weight * std::clamp(options_.mask[b], 0.0f, 1.0f) *
          Fade(in.received_ns[b], now_ns);
    }
    if (w > 0.0f) {
      graph::JointOverride o = target_[b];
      o.weight = w;
      if (!active_[b] || !SameOverride(o, applied_[b])) {
        sink.SetOverride(slot, o);
        applied_[b] = o;
        active_[b] = true;
      }
    } else if (active_[b]) {
      sink.ClearOverride(slot);
      active_[b] = false;
    }
  }
  const size_t morphs = std::min({in.morphs.size(), rest_morphs_.size(), applied_morphs_.size()});
  for (size_t i = 0; i < morphs; ++i) {
    if (in.morph_received_ns[i] == 0) continue;
    const float f = Fade(in.morph_received_ns[i], now_ns);
    const float v = rest_morphs_[i] + (in.morphs[i] - rest_morphs_[i]) * f;
    if (v != applied_morphs_[i]) {
      sink.SetMorph(static_cast<int>(i), v);
      applied_morphs_[i] = v;
    }
  }
  if (in.newest_ns > last_newest_ns_) {
    last_newest_ns_ = in.newest_ns;
    return in.newest_ns;
  }
  return 0;
}

void MarionetteDriver::Release(MarionetteSink& sink) {
  const BoneMap& map = rig_->map();
  for (size_t b = 0; b < static_cast<size_t>(kHumanBoneCount); ++b) {
    if (active_[b]) sink.ClearOverride(map.slot[b]);
    active_[b] = false;
  }
  for (size_t i = 0; i < applied_morphs_.size() && i < rest_morphs_.size(); ++i) {
    if (applied_morphs_[i] != rest_morphs_[i]) sink.SetMorph(static_cast<int>(i), rest_morphs_[i]);
    applied_morphs_[i] = rest_morphs_[i];
  }
}

}  // namespace posecast::vmc
