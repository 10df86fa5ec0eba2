// One populated instance of every message type, with every optional part present, for
// round-trip tests and fuzz seeds. Values are arbitrary but within every documented range.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "protocol/message_serialize.h"
#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol::testing {

struct SampleMessage {
  std::string name;
  std::vector<uint8_t> bytes;  // framed (5-byte header)
  size_t measured = 0;         // MeasureMessage
  std::function<WireError(const MessageView&, std::vector<uint8_t>&)> reencode;  // decode+encode
};

template <class M>
SampleMessage Sample(const std::string& name, const M& m) {
  SampleMessage s;
  s.name = name;
  s.measured = MeasureMessage(m);
  s.bytes = EncodeMessage(m);
  s.reencode = [](const MessageView& view, std::vector<uint8_t>& out) {
    M decoded;
    const WireError e = DecodeMessage(view, decoded);
    if (e == WireError::kNone) out = EncodeMessage(decoded);
    return e;
  };
  return s;
}

inline std::vector<SampleMessage> AllSampleMessages() {
  std::vector<SampleMessage> out;
  UdpCookie cookie{};
  for (size_t i = 0; i < cookie.size(); ++i) cookie[i] = static_cast<uint8_t>(i * 7 + 1);
  ContentHash hash{};
  for (size_t i = 0; i < hash.size(); ++i) hash[i] = static_cast<uint8_t>(255 - i);
  Placement placement;
  placement.translation[0] = 1.5f;
  placement.rotation[1] = 0.7071068f;
  placement.rotation[3] = 0.7071068f;
  placement.scale = 2.0f;

  out.push_back(Sample("hello", Hello{1, 3, Role::kController, "secret-token", "viewer-7"}));
  out.push_back(Sample("hello_answer", HelloAnswer{2, Role::kController, 0x1122334455667788ull, 60,
                                                   123456, 1 << 20, UdpMode::kSameAsTcp, "", 0,
                                                   cookie}));
  out.push_back(Sample("hello_answer_advertised",
                       HelloAnswer{2, Role::kViewer, 9, 60, 1, 65536, UdpMode::kAdvertised,
                                   "udp.example.internal", 31000, cookie}));
  out.push_back(Sample("error", Error{9, ErrorCode::kUnknownEntity, "no entity 12"}));
  out.push_back(Sample("ok", Ok{10}));
  out.push_back(Sample("ping", Ping{3, 987654321ull}));
  out.push_back(Sample("pong", Pong{3, 987654321ull, 5555ull, 77, 5000ull}));
  out.push_back(Sample("rig_catalogue_request", RigCatalogueRequest{11}));
  out.push_back(Sample("rig_catalogue", RigCatalogue{11,
                                                     {{"default", hash, 100000, 23, 1},
                                                      {"fox", hash, 162852, 24, 0}},
                                                     {"locomotion", "idle_only"}}));
  out.push_back(Sample("rig_info_request", RigInfoRequest{12, "default"}));
  {
    RigInfo info;
    info.request_id = 12;
    info.rig = "synthetic";
    info.content_hash = hash;
    info.size_h = 1.75f;
    info.codec = MakeSyntheticRig().codec;
    for (int j = 0; j < info.codec.num_joints(); ++j) {
      info.joint_names.push_back("joint_" + std::to_string(j));
    }
    out.push_back(Sample("rig_info", info));
  }
  out.push_back(Sample("asset_fetch", AssetFetch{13, hash, 65536, 4096}));
  out.push_back(
      Sample("asset_chunk", AssetChunk{13, hash, 100, 90, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}}));
  out.push_back(Sample("entity_list_request", EntityListRequest{14, 0}));
  out.push_back(Sample("entity_list_request_after", EntityListRequest{15, 4096}));
  out.push_back(Sample("entity_list", EntityList{14,
                                                 {{1, "demo", "default", "locomotion", placement},
                                                  {2, "fox", "fox", "idle_only", Placement{}}},
                                                 true}));
  out.push_back(Sample("entity_list_page", EntityList{15, {{4097, "a", "default", "g", placement}}, false}));
  out.push_back(
      Sample("entity_create", EntityCreate{15, "npc", "default", "locomotion", placement}));
  out.push_back(Sample("entity_created", EntityCreated{15, 3}));
  out.push_back(Sample("entity_destroy", EntityDestroy{16, 3}));
  {
    SetParameter p{17, 1, "speed", {}};
    p.value.type = ParamType::kVec3;
    p.value.f[0] = 1;
    p.value.f[1] = -2;
    p.value.f[2] = 0.5f;
    out.push_back(Sample("set_parameter_vec3", p));
    p.value = {};
    p.value.type = ParamType::kEnum;
    p.value.enum_name = "run";
    out.push_back(Sample("set_parameter_enum", p));
    p.value = {};
    p.value.type = ParamType::kBool;
    p.value.b = true;
    out.push_back(Sample("set_parameter_bool", p));
    p.value = {};
    p.value.type = ParamType::kInt;
    p.value.i = -42;
    out.push_back(Sample("set_parameter_int", p));
  }
  out.push_back(Sample("fire_trigger", FireTrigger{18, 1, "wave"}));
  {
    SetJointOverride o;
    o.request_id = 19;
    o.entity_id = 1;
    o.joint = "head";
    o.space = OverrideSpace::kModel;
    o.has_translation = true;
    o.translation[2] = 0.1f;
    o.weight = 0.5f;
    out.push_back(Sample("set_joint_override", o));
  }
  out.push_back(
      Sample("set_ik_target", SetIkTarget{20, 1, "left_arm", true, {0.3f, 1.2f, 0.4f}, 1.0f}));
  out.push_back(Sample("subscribe", Subscribe{21, 1, 2, Transport::kUdp, {1, 2, 3}}));
  out.push_back(Sample("unsubscribe", Unsubscribe{22, {2}}));
  out.push_back(Sample("frame_ack", FrameAck{{{1, 1000}, {2, 999}}}));
  out.push_back(Sample("events", Events{{{1000, 0.25f, 1, EventKind::kMarker, "footstep_left"},
                                         {1001, 0.0f, 1, EventKind::kStateEnter, "walk"}}}));
  out.push_back(Sample("pose_query", PoseQuery{23, 1, 990}));
  {
    PoseAnswer a;
    a.request_id = 23;
    a.entity_id = 1;
    a.tick = 990;
    a.model = {0, 0, -1, 0, 1, 0, 1, 0, 0, 4, 0, 5};
    a.joint_world.push_back({1, 0, 0, 0, 1, 0, 0, 0, 1, 0.1f, 0.2f, 0.3f});
    a.joint_world.push_back({0, 1, 0, -1, 0, 0, 0, 0, 1, 1, 2, 3});
    out.push_back(Sample("pose_answer", a));
  }
  {
    HitQuery q;
    q.request_id = 24;
    q.tick = 990;
    q.origin = {-5.0f, 1.65f, 0.0f};
    q.direction = {1.0f, 0.0f, 0.0f};
    q.entity_ids = {1, 7};
    out.push_back(Sample("hit_query", q));
    HitAnswer a;
    a.request_id = 24;
    a.tick = 990;
    a.hit = true;
    a.entity_id = 1;
    a.joint = 22;
    a.distance = 4.87f;
    a.point = {-0.13f, 1.65f, 0.0f};
    out.push_back(Sample("hit_answer", a));
  }
  out.push_back(Sample("stats_request", StatsRequest{24}));
  out.push_back(Sample(
      "stats", Stats{24, 5000, 60, 3, 2, 4, 800.0f, 1900.0f, 1, 10000, 2, 0, 480000, 123456}));
  return out;
}

}  // namespace posecast::protocol::testing
