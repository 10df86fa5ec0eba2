// Fuzzes the TCP stream parser and every message decoder: the input is a byte stream split into
// framed messages; each is decoded as its type, and a message that decodes must re-encode to
// exactly the same bytes (the encoding is canonical). Palette frames go to the block decoders.
// Stages (fuzz_reach.h): "message" (a complete framed message), "decoded" (one decoded as its
// type and re-encoded identically), and the frame stages of fuzz_protocol_fixture.h.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "protocol/message_serialize.h"
#include "tests/fuzz/fuzz_protocol_fixture.h"

namespace {

using namespace posecast::protocol;

template <class M>
void Check(const MessageView& view, std::span<const uint8_t> framed) {
  M m;
  if (DecodeMessage(view, m) != WireError::kNone) return;
  const std::vector<uint8_t> again = EncodeMessage(m);
  if (again.size() != framed.size() ||
      std::memcmp(again.data(), framed.data(), again.size()) != 0) {
    __builtin_trap();
  }
  ::posecast::fuzzing::Reached("decoded");
}

void DecodeOne(const MessageView& view, std::span<const uint8_t> framed,
               fuzzing::Receiver& receiver) {
  switch (view.type) {
    case MessageType::kHello:
      return Check<Hello>(view, framed);
    case MessageType::kHelloAnswer:
      return Check<HelloAnswer>(view, framed);
    case MessageType::kError:
      return Check<Error>(view, framed);
    case MessageType::kOk:
      return Check<Ok>(view, framed);
    case MessageType::kPing:
      return Check<Ping>(view, framed);
    case MessageType::kPong:
      return Check<Pong>(view, framed);
    case MessageType::kRigCatalogueRequest:
      return Check<RigCatalogueRequest>(view, framed);
    case MessageType::kRigCatalogue:
      return Check<RigCatalogue>(view, framed);
    case MessageType::kRigInfoRequest:
      return Check<RigInfoRequest>(view, framed);
    case MessageType::kRigInfo:
      return Check<RigInfo>(view, framed);
    case MessageType::kAssetFetch:
      return Check<AssetFetch>(view, framed);
    case MessageType::kAssetChunk:
      return Check<AssetChunk>(view, framed);
    case MessageType::kEntityListRequest:
      return Check<EntityListRequest>(view, framed);
    case MessageType::kEntityList:
      return Check<EntityList>(view, framed);
    case MessageType::kEntityCreate:
      return Check<EntityCreate>(view, framed);
    case MessageType::kEntityCreated:
      return Check<EntityCreated>(view, framed);
    case MessageType::kEntityDestroy:
      return Check<EntityDestroy>(view, framed);
    case MessageType::kSetParameter:
      return Check<SetParameter>(view, framed);
    case MessageType::kFireTrigger:
      return Check<FireTrigger>(view, framed);
    case MessageType::kSetJointOverride:
      return Check<SetJointOverride>(view, framed);
    case MessageType::kSetIkTarget:
      return Check<SetIkTarget>(view, framed);
    case MessageType::kSubscribe:
      return Check<Subscribe>(view, framed);
    case MessageType::kUnsubscribe:
      return Check<Unsubscribe>(view, framed);
    case MessageType::kPaletteFrame:
      receiver.DecodeFrame(view.payload);
      return;
    case MessageType::kFrameAck:
      return Check<FrameAck>(view, framed);
    case MessageType::kEvents:
      return Check<Events>(view, framed);
    case MessageType::kPoseQuery:
      return Check<PoseQuery>(view, framed);
    case MessageType::kPoseAnswer:
      return Check<PoseAnswer>(view, framed);
    case MessageType::kHitQuery:
      return Check<HitQuery>(view, framed);
    case MessageType::kHitAnswer:
      return Check<HitAnswer>(view, framed);
    case MessageType::kStatsRequest:
      return Check<StatsRequest>(view, framed);
    case MessageType::kStats:
      return Check<Stats>(view, framed);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static fuzzing::Receiver receiver;
  std::span<const uint8_t> rest(data, size);
  for (;;) {
    MessageView view;
    size_t consumed = 0;
    WireError error = WireError::kNone;
    if (ParseStreamMessage(rest, kMaxMessageBytes, view, consumed, error) !=
        ParseStatus::kComplete) {
      return 0;
    }
    ::posecast::fuzzing::Reached("message");
    DecodeOne(view, rest.first(consumed), receiver);
    rest = rest.subspan(consumed);
  }
}
