// Fuzzes the UDP datagram header and every datagram payload parser; frame datagrams go on to
// the block decoders with the fixed rig of fuzz_protocol_fixture.h.
#include <cstddef>
#include <cstdint>

#include "protocol/datagram.h"
#include "tests/fuzz/fuzz_protocol_fixture.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace posecast::protocol;
  static fuzzing::Receiver receiver;
  DatagramHeader header;
  std::span<const uint8_t> payload;
  if (ReadDatagram(std::span<const uint8_t>(data, size), header, payload) != WireError::kNone) {
    return 0;
  }
  switch (header.type) {
    case DatagramType::kBind: {
      DatagramBind bind;
      ReadBind(payload, bind);
      break;
    }
    case DatagramType::kBindAck: {
      DatagramBindAck ack;
      ReadBindAck(payload, ack);
      break;
    }
    case DatagramType::kFrameAck: {
      DatagramFrameAck ack;
      if (ReadFrameAck(payload, ack) == WireError::kNone && ack.acks.size() > kMaxDatagramAcks) {
        __builtin_trap();
      }
      break;
    }
    case DatagramType::kFrame:
      receiver.DecodeFrame(payload);
      break;
  }
  return 0;
}
