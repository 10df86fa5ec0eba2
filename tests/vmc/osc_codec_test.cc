// OSC through liblo: a tick's bundles stay within 1,400 bytes, complete and in order with
// Blend/Apply last; datagrams from other OSC writers (liblo's own serialiser, as oscsend uses)
// are read as plain messages and bundles, nested ones too; bad bytes are counted, never read
// past. The Performer's tick for the default character.
#include "server/vmc/osc_codec.h"

#include <gtest/gtest.h>
#include <lo/lo.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "server/daemon/rig_asset.h"
#include "server/vmc/humanoid_rig.h"
#include "server/vmc/performer.h"

namespace posecast::vmc {
namespace {

using Datagram = std::vector<uint8_t>;

struct Seen {
  VmcMessage::Kind kind;
  std::string name;
  glm::vec3 position;
  glm::quat rotation;
  float value;
};

std::vector<Seen> Parse(const Datagram& d, ParseStats* stats = nullptr) {
  std::vector<Seen> out;
  const ParseStats s = ParseDatagram(d, [&out](const VmcMessage& m) {
    out.push_back({m.kind, std::string(m.name), m.position, m.rotation, m.value});
  });
  if (stats != nullptr) *stats = s;
  return out;
}

// liblo's own serialisation of one message (what oscsend puts on the wire).
Datagram Serialise(const char* path, lo_message m) {
  size_t size = 0;
  void* bytes = lo_message_serialise(m, path, nullptr, &size);
  Datagram d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_message_free(m);
  return d;
}

lo_message BonePos(const char* name, float px, float qy, float qw) {
  lo_message m = lo_message_new();
  lo_message_add(m, "sfffffff", name, px, 0.0f, 0.0f, 0.0f, qy, 0.0f, qw);
  return m;
}

TEST(VmcOsc, BundlesStayWithinTheDatagramBudgetCompleteAndInOrder) {
  std::vector<Datagram> datagrams;
  BundleWriter w(kMaxDatagramBytes,
                 [&](std::span<const uint8_t> d) { datagrams.emplace_back(d.begin(), d.end()); });
  w.Ok(1);
  w.Time(12.5f);
  w.RootPos(glm::vec3(1, 2, 3), glm::quat(1, 0, 0, 0));
  for (int b = 0; b < kHumanBoneCount; ++b) {
    w.BonePos(HumanBoneName(b), glm::vec3(0.1f * static_cast<float>(b)), glm::quat(1, 0, 0, 0));
  }
  for (int i = 0; i < 80; ++i)
    w.BlendVal("blend_shape_" + std::to_string(i), 0.01f * static_cast<float>(i));
  w.BlendApply();
  const size_t bytes = w.Finish();
  ASSERT_GE(datagrams.size(), 5u);
  size_t total = 0;
  std::vector<Seen> all;
  for (size_t i = 0; i < datagrams.size(); ++i) {
    const Datagram& d = datagrams[i];
    total += d.size();
    EXPECT_LE(d.size(), kMaxDatagramBytes);
    ASSERT_GE(d.size(), 16u);
    EXPECT_EQ(std::memcmp(d.data(), "#bundle", 8), 0) << "datagram " << i << " is a bundle";
    ParseStats stats;
    const std::vector<Seen> seen = Parse(d, &stats);
    EXPECT_EQ(stats.malformed, 0);
    EXPECT_EQ(stats.messages, static_cast<int>(seen.size()));
    all.insert(all.end(), seen.begin(), seen.end());
    // Packed: the next datagram's first message would not have fitted into this one.
    if (i + 1 < datagrams.size()) {
      const uint8_t* next = datagrams[i + 1].data() + 16;  // its first element's size field
      const size_t first = (size_t{next[0]} << 24) | (size_t{next[1]} << 16) |
                           (size_t{next[2]} << 8) | size_t{next[3]};
      EXPECT_GT(d.size() + 4 + first, kMaxDatagramBytes) << i;
    }
  }
  EXPECT_EQ(total, bytes);
  ASSERT_EQ(all.size(), 3u + kHumanBoneCount + 80u + 1u);
  EXPECT_EQ(all[0].kind, VmcMessage::Kind::kOk);
  EXPECT_EQ(all[1].kind, VmcMessage::Kind::kTime);
  EXPECT_EQ(all[1].value, 12.5f);
  EXPECT_EQ(all[2].kind, VmcMessage::Kind::kRootPos);
  EXPECT_EQ(all[2].position, glm::vec3(1, 2, 3));
  for (int b = 0; b < kHumanBoneCount; ++b) {
    EXPECT_EQ(all[3 + b].kind, VmcMessage::Kind::kBonePos);
    EXPECT_EQ(all[3 + b].name, HumanBoneName(b));
  }
  EXPECT_EQ(all[3 + kHumanBoneCount + 79].name, "blend_shape_79");
  EXPECT_EQ(all.back().kind, VmcMessage::Kind::kBlendApply);
}

TEST(VmcOsc, ReadsPlainMessagesFromLiblosSerialiser) {
  const Datagram d = Serialise("/VMC/Ext/Bone/Pos", BonePos("Head", 0.5f, 0.7071068f, 0.7071068f));
  ParseStats stats;
  const std::vector<Seen> seen = Parse(d, &stats);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, VmcMessage::Kind::kBonePos);
  EXPECT_EQ(seen[0].name, "Head");
  EXPECT_EQ(seen[0].position, glm::vec3(0.5f, 0, 0));
  EXPECT_EQ(seen[0].rotation, glm::quat(0.7071068f, 0, 0.7071068f, 0));
  // Root/Pos of v2.1 (scale and offset after the pose): the extra arguments are ignored.
  lo_message root = lo_message_new();
  lo_message_add(root, "sffffffffffffff", "root", 1.0f, 2.0f, 3.0f, 0.0f, 0.0f, 0.0f, 1.0f, 1.0f,
                 1.0f, 1.0f, 0.0f, 0.0f, 0.0f);
  const std::vector<Seen> r = Parse(Serialise("/VMC/Ext/Root/Pos", root));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].position, glm::vec3(1, 2, 3));
  lo_message blend = lo_message_new();
  lo_message_add(blend, "sf", "Blink", 0.25f);
  const std::vector<Seen> b = Parse(Serialise("/VMC/Ext/Blend/Val", blend));
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].value, 0.25f);
}

TEST(VmcOsc, IgnoresWrongTypesTooFewArgumentsAndOtherAddresses) {
  auto ignored = [](const char* path, const char* types, auto... args) {
    lo_message m = lo_message_new();
    lo_message_add(m, types, args...);
    ParseStats stats;
    const std::vector<Seen> seen = Parse(Serialise(path, m), &stats);
    EXPECT_TRUE(seen.empty()) << path << " " << types;
    EXPECT_EQ(stats.ignored, 1) << path << " " << types;
  };
  ignored("/VMC/Ext/Bone/Pos", "sffffffi", "Head", 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 1);
  ignored("/VMC/Ext/Bone/Pos", "sffff", "Head", 0.f, 0.f, 0.f, 0.f);
  ignored("/VMC/Ext/Blend/Val", "si", "A", 1);
  ignored("/VMC/Ext/Cam", "sffffffff", "c", 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 1.f, 60.f);
  ignored("/VMC/Ext/OK", "f", 1.0f);
}

TEST(VmcOsc, ReadsNestedBundlesAndCountsBadBytes) {
  const lo_timetag immediate = {0u, 1u};  // LO_TT_IMMEDIATE is a C compound literal
  lo_bundle outer = lo_bundle_new(immediate);
  lo_bundle inner = lo_bundle_new(immediate);
  lo_bundle_add_message(inner, "/VMC/Ext/Bone/Pos", BonePos("Neck", 0, 0, 1));
  lo_bundle_add_message(outer, "/VMC/Ext/Bone/Pos", BonePos("Hips", 0, 0, 1));
  lo_bundle_add_bundle(outer, inner);
  lo_bundle_add_message(outer, "/VMC/Ext/Blend/Apply", lo_message_new());
  size_t size = 0;
  void* bytes = lo_bundle_serialise(outer, nullptr, &size);
  Datagram d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_bundle_free_recursive(outer);
  const std::vector<Seen> seen = Parse(d);
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(seen[0].name, "Hips");
  EXPECT_EQ(seen[1].name, "Neck");
  EXPECT_EQ(seen[2].kind, VmcMessage::Kind::kBlendApply);

  // Every truncation of it reads what is complete and counts the rest, without reading past
  // it; a cut at an element's end is a shorter, valid bundle.
  std::vector<size_t> ends = {16};
  for (size_t at = 16; at + 4 <= d.size();) {
    at += 4 + ((size_t{d[at]} << 24) | (size_t{d[at + 1]} << 16) | (size_t{d[at + 2]} << 8) |
               d[at + 3]);
    ends.push_back(at);
  }
  for (size_t n = 1; n < d.size(); ++n) {
    Datagram cut(d.begin(), d.begin() + static_cast<ptrdiff_t>(n));
    ParseStats stats;
    const std::vector<Seen> part = Parse(cut, &stats);
    EXPECT_LE(part.size(), 3u);
    const bool at_end = std::find(ends.begin(), ends.end(), n) != ends.end();
    EXPECT_EQ(stats.malformed == 0, at_end) << n;
  }
  // An element size beyond the datagram, or not a multiple of 4.
  Datagram bad = d;
  bad[16] = 0x7f;
  ParseStats stats;
  EXPECT_TRUE(Parse(bad, &stats).empty());
  EXPECT_EQ(stats.malformed, 1);
  bad = d;
  bad[19] += 1;
  EXPECT_TRUE(Parse(bad, &stats).empty());
  EXPECT_EQ(stats.malformed, 1);
  const Datagram garbage = {'/', 'V', 'M', 'C', 0xff, 0xfe, 0x00, 0x01};
  EXPECT_TRUE(Parse(garbage, &stats).empty());
  EXPECT_EQ(stats.malformed, 1);
}

TEST(VmcPerformer, OneTickOfTheDefaultCharacter) {
  std::string error;
  const auto asset = daemon::LoadRigAsset("default", "default", &error);
  ASSERT_NE(asset, nullptr) << error;
  const anim::Skeleton& s = asset->rig->skeleton;
  HumanoidRig rig;
  ASSERT_TRUE(HumanoidRig::Build(s, DefaultCharacterMap(s), &rig, &error)) << error;
  ASSERT_EQ(asset->morph_names, std::vector<std::string>{"breathe"});
  Performer performer(rig, asset->morph_names);
  PerformerFrame frame = performer.MakeFrame();
  frame.local = s.rest_pose;
  frame.morphs = {0.5f};
  frame.seconds = 3.0;
  std::vector<Datagram> datagrams;
  const size_t bytes = performer.Encode(
      frame, [&](std::span<const uint8_t> d) { datagrams.emplace_back(d.begin(), d.end()); });
  std::vector<Seen> all;
  for (const Datagram& d : datagrams) {
    EXPECT_LE(d.size(), kMaxDatagramBytes);
    const std::vector<Seen> seen = Parse(d);
    all.insert(all.end(), seen.begin(), seen.end());
  }
  ASSERT_EQ(all.size(), 3u + 22u + 1u + 1u);
  EXPECT_EQ(all[0].kind, VmcMessage::Kind::kOk);
  EXPECT_EQ(all[1].value, 3.0f);
  EXPECT_EQ(all[2].kind, VmcMessage::Kind::kRootPos);
  EXPECT_EQ(all[3].name, "Hips");
  EXPECT_NEAR(all[3].position.y, 0.95f, 1e-6f);
  EXPECT_EQ(all[3 + 22].kind, VmcMessage::Kind::kBlendVal);
  EXPECT_EQ(all[3 + 22].name, "breathe");
  EXPECT_EQ(all[3 + 22].value, 0.5f);
  EXPECT_EQ(all.back().kind, VmcMessage::Kind::kBlendApply);
  // The left upper arm, 53 degrees down at rest, in Unity's frame: its +X (left, glTF) is
  // Unity's -X, and the arm hangs down there: rotating Unity's left (-X) gives (-0.6, -0.8, 0).
  for (const Seen& m : all) {
    if (m.name != "LeftUpperArm") continue;
    const glm::vec3 arm = m.rotation * glm::vec3(-1, 0, 0);
    EXPECT_NEAR(glm::length(arm - glm::vec3(-0.6f, -0.8f, 0.0f)), 0.0f, 1e-4f);
  }
  EXPECT_EQ(datagrams.size(), 2u);
  std::printf("VMC out, default character: %zu bytes in %zu datagrams per tick\n", bytes,
              datagrams.size());
}

}  // namespace
}  // namespace posecast::vmc
