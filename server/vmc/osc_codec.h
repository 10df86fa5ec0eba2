// VMC on OSC, through liblo: the messages posecast sends (built into bundles that each fit one
// datagram) and the ones it reads from a datagram (a single message or a bundle). OSC encoding
// and decoding is liblo's (lo_message_*, lo_bundle_*); only the bundle framing of received
// datagrams is walked here, because liblo 0.31 has no public bundle decoder other than a
// socket-owning lo_server (which binds every interface, and VMC input must bind loopback).
// Values are in Unity's frame, as on the wire (unity_frame.h converts).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <span>
#include <string_view>
#include <vector>

namespace posecast::vmc {

inline constexpr size_t kMaxDatagramBytes = 1400;  // never IP-fragmented on common paths
inline constexpr size_t kMaxVmcNameBytes = 64;     // bone and blend names we send or accept

// One VMC message read from a datagram. Anything else (unknown addresses, wrong types, too few
// arguments) is not passed on, per the spec; extra arguments are ignored.
struct VmcMessage {
  enum class Kind : uint8_t { kOk, kTime, kRootPos, kBonePos, kBlendVal, kBlendApply };
  Kind kind = Kind::kOk;
  std::string_view name;  // Root/Pos, Bone/Pos, Blend/Val: valid during the callback only
  glm::vec3 position{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  float value = 0.0f;  // Blend/Val value, /VMC/Ext/T time
  int32_t loaded = 0;  // /VMC/Ext/OK
};

struct ParseStats {
  int messages = 0;   // OSC messages found
  int vmc = 0;        // passed on as VmcMessage
  int ignored = 0;    // well-formed, not VMC input (other addresses, wrong or too few arguments)
  int malformed = 0;  // not OSC (bad framing, strings, type tags)
};

// Reads one datagram: an OSC message, or a bundle of messages and bundles (nested up to 8
// deep), in order. Never throws and never reads outside `datagram`.
ParseStats ParseDatagram(std::span<const uint8_t> datagram,
                         const std::function<void(const VmcMessage&)>& on_message);

// Builds a tick's messages into OSC bundles (immediate time tag) of at most max_bytes each,
// every datagram a complete bundle, messages in the order added (a new bundle starts when the
// next message would not fit). Each finished datagram goes to `emit`.
class BundleWriter {
 public:
  using Emit = std::function<void(std::span<const uint8_t>)>;
  BundleWriter(size_t max_bytes, Emit emit);
  ~BundleWriter();
  BundleWriter(const BundleWriter&) = delete;
  BundleWriter& operator=(const BundleWriter&) = delete;

  void Ok(int32_t loaded);                               // /VMC/Ext/OK i
  void Time(float seconds);                              // /VMC/Ext/T f
  void RootPos(const glm::vec3& p, const glm::quat& q);  // /VMC/Ext/Root/Pos "root" 7f
  void BonePos(std::string_view bone, const glm::vec3& p, const glm::quat& q);
  void BlendVal(std::string_view name, float value);
  void BlendApply();
  // Emits the bundle in progress; returns the bytes emitted since the last Finish.
  size_t Finish();
  int datagrams() const { return datagrams_; }

 private:
  void Add(const char* path, void* message);  // takes the lo_message
  void EmitPending();
  size_t max_bytes_;
  Emit emit_;
  void* bundle_ = nullptr;  // lo_bundle
  size_t pending_bytes_ = 0;
  size_t emitted_ = 0;
  int datagrams_ = 0;
  std::vector<uint8_t> buffer_;
};

}  // namespace posecast::vmc
