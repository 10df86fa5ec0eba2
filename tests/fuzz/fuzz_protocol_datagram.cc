// Fuzzes the UDP datagram header and every datagram payload parser; frame datagrams go on to
// the block decoders with the fixed rig of fuzz_protocol_fixture.h. Each input is read twice:
// as it came (almost every mutation fails the checksum, which must be refused) and with its
// checksum made right, so the mutations also reach the payload decoders behind it. Stages
// (fuzz_reach.h): "datagram" (accepted as it came, checksum included), "bind", "bind_ack",
// "frame_ack" (a payload of that type decoded), and the frame stages of fuzz_protocol_fixture.h.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include "protocol/datagram.h"
#include "tests/fuzz/fuzz_protocol_fixture.h"

namespace {

using namespace posecast::protocol;

void ReadAll(std::span<const uint8_t> datagram, fuzzing::Receiver& receiver) {
  DatagramHeader header;
  std::span<const uint8_t> payload;
  if (ReadDatagram(datagram, header, payload) != WireError::kNone) return;
  switch (header.type) {
    case DatagramType::kBind: {
      DatagramBind bind;
      if (ReadBind(payload, bind) == WireError::kNone) ::posecast::fuzzing::Reached("bind");
      break;
    }
    case DatagramType::kBindAck: {
      DatagramBindAck ack;
      if (ReadBindAck(payload, ack) == WireError::kNone) ::posecast::fuzzing::Reached("bind_ack");
      break;
    }
    case DatagramType::kFrameAck: {
      DatagramFrameAck ack;
      if (ReadFrameAck(payload, ack) == WireError::kNone) {
        if (ack.acks.size() > kMaxDatagramAcks) __builtin_trap();
        ::posecast::fuzzing::Reached("frame_ack");
      }
      break;
    }
    case DatagramType::kFrame:
      receiver.DecodeFrame(payload);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static fuzzing::Receiver receiver;
  const std::span<const uint8_t> input(data, size);
  {
    DatagramHeader header;
    std::span<const uint8_t> payload;
    if (ReadDatagram(input, header, payload) == WireError::kNone)
      ::posecast::fuzzing::Reached("datagram");
  }
  ReadAll(input, receiver);
  if (size < kDatagramHeaderBytes || size > kMaxDatagramBytes) return 0;
  static std::array<uint8_t, kMaxDatagramBytes> fixed;
  std::copy(data, data + size, fixed.begin());
  const std::span<uint8_t> d(fixed.data(), size);
  StampDatagramChecksum(d);
  DatagramHeader header;
  std::span<const uint8_t> payload;
  const WireError err = ReadDatagram(d, header, payload);
  if (err == WireError::kBadChecksum) __builtin_trap();  // the checksum was just made right
  ReadAll(d, receiver);
  return 0;
}
