// VMC in without sockets, on simulated time: which senders are heard, unknown names warned about
// once, blend values committed at Apply; a bone holds for 2 s then fades over 0.5 s, only changes
// reach the entity, weight and mask confine the input, and a tick's Apply never allocates.
#include "server/vmc/marionette.h"

#include <gtest/gtest.h>
#include <lo/lo.h>

#include <string>
#include <vector>

#include "server/daemon/rig_asset.h"
#include "server/vmc/unity_frame.h"
#include "support/alloc_counter.h"

namespace posecast::vmc {
namespace {

constexpr int64_t kMs = 1'000'000;

using Datagram = std::vector<uint8_t>;

Datagram Message(const char* path, lo_message m) {
  size_t size = 0;
  void* bytes = lo_message_serialise(m, path, nullptr, &size);
  Datagram d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_message_free(m);
  return d;
}

Datagram Bone(const char* name, glm::quat q, glm::vec3 p = glm::vec3(0)) {
  lo_message m = lo_message_new();
  lo_message_add(m, "sfffffff", name, p.x, p.y, p.z, q.x, q.y, q.z, q.w);
  return Message("/VMC/Ext/Bone/Pos", m);
}

Datagram Blend(const char* name, float v) {
  lo_message m = lo_message_new();
  lo_message_add(m, "sf", name, v);
  return Message("/VMC/Ext/Blend/Val", m);
}

Datagram Apply() { return Message("/VMC/Ext/Blend/Apply", lo_message_new()); }

SourceAddress Addr(const char* text) {
  SourceAddress a;
  EXPECT_TRUE(SourceAddress::Parse(text, &a)) << text;
  return a;
}

struct Fixture {
  std::shared_ptr<const daemon::LoadedRig> asset;
  HumanoidRig rig;
  Fixture() {
    std::string error;
    asset = daemon::LoadRigAsset("default", "default", &error);
    EXPECT_NE(asset, nullptr) << error;
    EXPECT_TRUE(HumanoidRig::Build(asset->rig->skeleton, DefaultCharacterMap(asset->rig->skeleton),
                                   &rig, &error))
        << error;
  }
  int Slot(const char* bone) const {
    return rig.map().slot[static_cast<size_t>(FindHumanBone(bone))];
  }
};

// Records what the driver changes.
struct Recorder final : MarionetteSink {
  struct Call {
    char what;  // 's'et, 'c'lear, 'm'orph
    int index;
    graph::JointOverride o;
    float morph = 0;
  };
  std::vector<Call> calls;
  void SetOverride(int slot, const graph::JointOverride& o) override {
    calls.push_back({'s', slot, o});
  }
  void ClearOverride(int slot) override { calls.push_back({'c', slot, {}}); }
  void SetMorph(int index, float w) override { calls.push_back({'m', index, {}, w}); }
};

TEST(VmcMarionette, HearsLoopbackOrTheConfiguredSourcesOnly) {
  MarionetteDecoder loopback_only({}, SourceFilter(), nullptr);
  MarionetteInput in = loopback_only.MakeInput();
  const Datagram head = Bone("Head", glm::quat(1, 0, 0, 0));
  EXPECT_TRUE(loopback_only.Receive(head, Addr("127.0.0.1"), 1, in));
  EXPECT_TRUE(loopback_only.Receive(head, Addr("::1"), 1, in));
  EXPECT_TRUE(loopback_only.Receive(head, Addr("::ffff:127.0.0.9"), 1, in));
  EXPECT_FALSE(loopback_only.Receive(head, Addr("192.168.1.20"), 1, in));
  EXPECT_FALSE(loopback_only.Receive(head, Addr("fe80::1"), 1, in));
  EXPECT_EQ(loopback_only.counters().refused, 2u);

  MarionetteDecoder listed({}, SourceFilter({Addr("192.168.1.20")}), nullptr);
  MarionetteInput in2 = listed.MakeInput();
  EXPECT_TRUE(listed.Receive(head, Addr("192.168.1.20"), 1, in2));
  EXPECT_FALSE(listed.Receive(head, Addr("192.168.1.21"), 1, in2));
  EXPECT_FALSE(listed.Receive(head, Addr("127.0.0.1"), 1, in2));  // only the listed ones
  EXPECT_TRUE(in2.pose.present[FindHumanBone("Head")]);
  // A refused datagram changed nothing.
  MarionetteInput untouched = listed.MakeInput();
  EXPECT_FALSE(listed.Receive(head, Addr("10.0.0.1"), 5, untouched));
  EXPECT_FALSE(untouched.pose.present[FindHumanBone("Head")]);
  EXPECT_EQ(untouched.newest_ns, 0);
}

TEST(VmcMarionette, TakesBonesAsTheyComeAndWarnsOnceAboutUnknownNames) {
  std::vector<std::string> warnings;
  MarionetteDecoder d({"breathe"}, SourceFilter(),
                      [&](const std::string& w) { warnings.push_back(w); });
  MarionetteInput in = d.MakeInput();
  const SourceAddress lo = Addr("127.0.0.1");
  // No /VMC/Ext/OK needed first; the rotation arrives in Unity's frame and is kept in glTF's.
  const glm::quat q = glm::normalize(glm::quat(0.9f, 0.1f, 0.3f, 0.2f));
  ASSERT_TRUE(d.Receive(Bone("Head", q, glm::vec3(1, 2, 3)), lo, 7 * kMs, in));
  const size_t head = static_cast<size_t>(FindHumanBone("Head"));
  EXPECT_TRUE(in.pose.present[head]);
  EXPECT_NEAR(
      glm::length(glm::vec4(in.pose.bones[head].rotation.x, in.pose.bones[head].rotation.y,
                            in.pose.bones[head].rotation.z, in.pose.bones[head].rotation.w) -
                  glm::vec4(q.x, -q.y, -q.z, q.w)),
      0.0f, 1e-6f);
  EXPECT_EQ(in.pose.bones[head].position, glm::vec3(-1, 2, 3));
  EXPECT_EQ(in.received_ns[head], 7 * kMs);
  EXPECT_EQ(in.newest_ns, 7 * kMs);
  d.Receive(Bone("Tail", q), lo, 8 * kMs, in);
  d.Receive(Bone("Tail", q), lo, 9 * kMs, in);
  d.Receive(Bone("LastBone", q), lo, 9 * kMs, in);  // the enum's end, sent by some: no warning
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], "unknown bone 'Tail' ignored");
  EXPECT_EQ(d.counters().unknown_bones, 2u);
  EXPECT_EQ(in.newest_ns, 7 * kMs);
  // Blend values wait for Apply; names match ignoring case; unknown ones warn once.
  d.Receive(Blend("BREATHE", 0.75f), lo, 10 * kMs, in);
  d.Receive(Blend("Joy", 1.0f), lo, 10 * kMs, in);
  EXPECT_EQ(in.morph_received_ns[0], 0);
  d.Receive(Apply(), lo, 11 * kMs, in);
  EXPECT_EQ(in.morphs[0], 0.75f);
  EXPECT_EQ(in.morph_received_ns[0], 11 * kMs);
  EXPECT_EQ(warnings.back(), "unknown blend shape 'Joy' ignored");
  // Values that are no pose are ignored: zero or non-finite rotations, far-away positions.
  const float nan = std::nanf("");
  d.Receive(Bone("Neck", glm::quat(0, 0, 0, 0)), lo, 12 * kMs, in);
  d.Receive(Bone("Neck", glm::quat(nan, 0, 0, 1)), lo, 12 * kMs, in);
  d.Receive(Bone("Neck", glm::quat(1, 0, 0, 0), glm::vec3(1e9f, 0, 0)), lo, 12 * kMs, in);
  EXPECT_FALSE(in.pose.present[FindHumanBone("Neck")]);
  EXPECT_EQ(d.counters().ignored, 3u);
}

TEST(VmcMarionette, ABoneHoldsTwoSecondsThenFadesOverHalfASecond) {
  Fixture f;
  MarionetteDecoder d({"breathe"}, SourceFilter(), nullptr);
  MarionetteInput in = d.MakeInput();
  MarionetteOptions options;
  options.mask = MarionetteOptions::MaskAll();
  MarionetteDriver driver(f.rig, options, {0.0f});
  const SourceAddress lo = Addr("127.0.0.1");
  const glm::quat turn = GltfToUnity(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0)));
  ASSERT_TRUE(d.Receive(Bone("Head", turn), lo, 1000 * kMs, in));
  d.Receive(Blend("breathe", 0.8f), lo, 1000 * kMs, in);
  d.Receive(Apply(), lo, 1000 * kMs, in);
  Recorder r;
  EXPECT_EQ(driver.Apply(in, 1000 * kMs, r), 1000 * kMs);  // newly applied input
  ASSERT_EQ(r.calls.size(), 2u);
  EXPECT_EQ(r.calls[0].what, 's');
  EXPECT_EQ(r.calls[0].index, f.Slot("Head"));
  EXPECT_EQ(r.calls[0].o.weight, 1.0f);
  EXPECT_FALSE(r.calls[0].o.model_space);
  EXPECT_EQ(r.calls[1].what, 'm');
  EXPECT_EQ(r.calls[1].morph, 0.8f);
  // Held: nothing changes, nothing is written, up to 2 s after the message.
  for (int64_t t = 1016; t <= 3000; t += 16) {
    r.calls.clear();
    EXPECT_EQ(driver.Apply(in, t * kMs, r), 0);
    EXPECT_TRUE(r.calls.empty()) << t;
  }
  // Fading: half way at 2.25 s of silence.
  r.calls.clear();
  driver.Apply(in, 3250 * kMs, r);
  ASSERT_EQ(r.calls.size(), 2u);
  EXPECT_FLOAT_EQ(r.calls[0].o.weight, 0.5f);
  EXPECT_EQ(r.calls[0].o.rotation, r.calls[0].o.rotation);
  EXPECT_FLOAT_EQ(r.calls[1].morph, 0.4f);
  // Back to the graph at 2.5 s: the override is cleared, the morph at its rest weight; once.
  r.calls.clear();
  driver.Apply(in, 3500 * kMs, r);
  ASSERT_EQ(r.calls.size(), 2u);
  EXPECT_EQ(r.calls[0].what, 'c');
  EXPECT_EQ(r.calls[0].index, f.Slot("Head"));
  EXPECT_EQ(r.calls[1].morph, 0.0f);
  r.calls.clear();
  driver.Apply(in, 4000 * kMs, r);
  EXPECT_TRUE(r.calls.empty());
  // A new message takes over again at full weight.
  d.Receive(Bone("Head", turn), lo, 5000 * kMs, in);
  driver.Apply(in, 5010 * kMs, r);
  ASSERT_EQ(r.calls.size(), 1u);
  EXPECT_EQ(r.calls[0].o.weight, 1.0f);
}

// Positions move the character only through the root and the Hips; a sender's positions of other
// bones (some send the rig's offsets, some zeros) change nothing.
TEST(VmcMarionette, OnlyTheRootAndHipsPositionsMoveTheCharacter) {
  Fixture f;
  MarionetteDecoder d({}, SourceFilter(), nullptr);
  MarionetteInput in = d.MakeInput();
  MarionetteOptions options;
  options.mask = MarionetteOptions::MaskAll();
  MarionetteDriver driver(f.rig, options, {});
  const SourceAddress lo = Addr("127.0.0.1");
  const glm::quat nod = GltfToUnity(glm::angleAxis(glm::radians(20.0f), glm::vec3(1, 0, 0)));
  d.Receive(Bone("Hips", glm::quat(1, 0, 0, 0), glm::vec3(0.5f, 1.0f, 0.25f)), lo, kMs, in);
  d.Receive(Bone("Head", nod, glm::vec3(0.0f, 0.1f, 0.0f)), lo, kMs, in);
  Recorder r;
  driver.Apply(in, kMs, r);
  ASSERT_EQ(r.calls.size(), 2u);
  const Recorder::Call hips = r.calls[0], head = r.calls[1];
  EXPECT_EQ(hips.index, f.Slot("Hips"));
  EXPECT_TRUE(hips.o.model_space && hips.o.has_translation);
  // Unity (0.5, 1, 0.25) is glTF (-0.5, 1, 0.25).
  EXPECT_NEAR(glm::length(hips.o.translation - glm::vec3(-0.5f, 1.0f, 0.25f)), 0.0f, 1e-6f);
  EXPECT_EQ(head.index, f.Slot("Head"));
  EXPECT_FALSE(head.o.has_translation);
  // The head sent again with another position: the same override, so nothing is written.
  d.Receive(Bone("Head", nod, glm::vec3(3.0f, -2.0f, 7.0f)), lo, 2 * kMs, in);
  r.calls.clear();
  driver.Apply(in, 2 * kMs, r);
  EXPECT_TRUE(r.calls.empty());
  // The Hips moved: its translation follows; the root's position and turn compose onto it.
  d.Receive(Bone("Hips", glm::quat(1, 0, 0, 0), glm::vec3(0.0f, 1.0f, 0.0f)), lo, 3 * kMs, in);
  lo_message root = lo_message_new();
  const glm::quat turn = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));  // Unity
  lo_message_add(root, "sfffffff", "root", 2.0f, 0.0f, 0.0f, turn.x, turn.y, turn.z, turn.w);
  d.Receive(Message("/VMC/Ext/Root/Pos", root), lo, 3 * kMs, in);
  r.calls.clear();
  driver.Apply(in, 3 * kMs, r);
  ASSERT_FALSE(r.calls.empty());
  EXPECT_EQ(r.calls[0].index, f.Slot("Hips"));
  const glm::quat turn_gltf = UnityToGltf(turn);
  EXPECT_NEAR(glm::length(r.calls[0].o.translation -
                          (turn_gltf * glm::vec3(0, 1, 0) + glm::vec3(-2, 0, 0))),
              0.0f, 1e-5f);
  for (const Recorder::Call& c : r.calls) {
    if (c.index != f.Slot("Hips")) {
      EXPECT_FALSE(c.o.has_translation) << c.index;
    }
  }
}

TEST(VmcMarionette, WeightAndMaskConfineTheInput) {
  Fixture f;
  MarionetteDecoder d({}, SourceFilter(), nullptr);
  MarionetteInput in = d.MakeInput();
  const SourceAddress lo = Addr("127.0.0.1");
  for (int b = 0; b < kHumanBoneCount; ++b) {
    d.Receive(Bone(std::string(HumanBoneName(b)).c_str(), glm::quat(1, 0, 0, 0)), lo, kMs, in);
  }
  MarionetteOptions options;  // arms only (the left one and everything below it), at 0.5
  options.weight = 0.5f;
  for (int b = 0; b < kHumanBoneCount; ++b) {
    options.mask[static_cast<size_t>(b)] =
        IsHumanAncestor(FindHumanBone("LeftShoulder"), b) ? 1.0f : 0.0f;
  }
  MarionetteDriver driver(f.rig, options, {});
  Recorder r;
  driver.Apply(in, kMs, r);
  std::vector<int> slots;
  for (const auto& c : r.calls) {
    EXPECT_EQ(c.what, 's');
    EXPECT_EQ(c.o.weight, 0.5f);
    slots.push_back(c.index);
  }
  EXPECT_EQ(slots, (std::vector<int>{f.Slot("LeftShoulder"), f.Slot("LeftUpperArm"),
                                     f.Slot("LeftLowerArm"), f.Slot("LeftHand")}));
}

TEST(VmcMarionette, ATicksApplyNeverAllocates) {
  Fixture f;
  MarionetteDecoder d({"breathe"}, SourceFilter(), nullptr);
  MarionetteInput in = d.MakeInput();
  const SourceAddress lo = Addr("127.0.0.1");
  for (int b = 0; b < kHumanBoneCount; ++b) {
    d.Receive(Bone(std::string(HumanBoneName(b)).c_str(), glm::quat(1, 0, 0, 0)), lo, kMs, in);
  }
  d.Receive(Blend("breathe", 0.3f), lo, kMs, in);
  d.Receive(Apply(), lo, kMs, in);
  MarionetteOptions options;
  options.mask = MarionetteOptions::MaskAll();
  MarionetteDriver driver(f.rig, options, {0.0f});
  struct Null final : MarionetteSink {
    int calls = 0;
    void SetOverride(int, const graph::JointOverride&) override { ++calls; }
    void ClearOverride(int) override { ++calls; }
    void SetMorph(int, float) override { ++calls; }
  } sink;
  const long before = test::AllocationCount();
  for (int64_t t = 0; t < 200; ++t)
    driver.Apply(in, kMs + t * 16 * kMs, sink);  // holds, fades, clears
  EXPECT_EQ(test::AllocationCount(), before);
  EXPECT_GT(sink.calls, 22);
}

}  // namespace
}  // namespace posecast::vmc
