// Fuzzes the report decoders. Input layout: byte 0 picks the decoder (mod 4: generic HID,
// Switch Pro, Xbox 360, Xbox One GIP). For generic HID, bytes 1-2 are a little-endian
// descriptor length and the descriptor follows. The rest is split into reports at 0xff 0x00
// boundaries (so one input can hold a sequence), each decoded, fed to the device's handshake
// session and applied to a standard pad through the shipped-style mapping. Stages
// (fuzz_reach.h): "decoder" (one was made), "decoded" (a report decoded and mapped).
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "server/input/device_source.h"
#include "server/input/hid_report_decoder.h"
#include "server/input/pad_mapping.h"
#include "server/input/protocol_decoders.h"
#include "tests/fuzz/fuzz_reach.h"

using namespace posecast::input;

namespace {

const PadMappingSet& Mappings() {
  static const PadMappingSet set = [] {
    PadMappingSet s;
    std::string error;
    ParsePadMappings(
        "[[pad]]\nprotocol = \"hid\"\nleftx = \"x\"\nlefty = \"~y\"\nlefttrigger = \"+z\"\n"
        "righttrigger = \"rz\"\na = \"b1\"\nb = \"hat_switch.up\"\nguide = \"ac_home\"\n"
        "[[pad]]\nprotocol = \"xbox360\"\nleftx = \"x\"\nlefty = \"-y\"\na = \"b13\"\n"
        "[[pad]]\nprotocol = \"xbox_one_gip\"\nrightx = \"rx\"\nguide = \"system_main_menu\"\n",
        "fuzz", s, error);
    return s;
  }();
  return set;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::span<const uint8_t> rest(data + 1, size - 1);
  DeviceInfo device;
  device.bus = DeviceBus::kUsb;
  std::span<const uint8_t> descriptor;
  switch (data[0] % 4) {
    case 0: {
      if (rest.size() < 2) return 0;
      const size_t length = rest[0] | (rest[1] << 8);
      rest = rest.subspan(2);
      if (length > rest.size()) return 0;
      descriptor = rest.first(length);
      rest = rest.subspan(length);
      device.vendor_id = 0x1234;
      break;
    }
    case 1:
      device.vendor_id = 0x057e;
      device.product_id = 0x2009;
      break;
    case 2:
      device.protocol = DeviceProtocol::kXbox360;
      break;
    default:
      device.protocol = DeviceProtocol::kXboxOneGip;
      break;
  }
  std::string error;
  std::unique_ptr<ReportDecoder> decoder = MakeDecoder(device, descriptor, error);
  if (decoder == nullptr) return 0;
  posecast::fuzzing::Reached("decoder");
  std::unique_ptr<ProtocolSession> session = MakeSession(device);
  std::vector<Packet> packets;
  if (session) session->Start(packets);
  PadMapper mapper(Mappings().Find(device));
  PadState state;
  DecodedReport out;
  decoder->Reserve(out);
  size_t start = 0;
  for (size_t i = 0; i <= rest.size(); ++i) {
    const bool boundary = i + 1 < rest.size() && rest[i] == 0xff && rest[i + 1] == 0x00;
    if (!boundary && i != rest.size()) continue;
    const std::span<const uint8_t> report = rest.subspan(start, i - start);
    if (session) {
      session->OnInput(report, packets);
      session->OnIdle(packets);
    }
    if (decoder->Decode(report, out) == DecodeStatus::kOk) {
      mapper.Apply(out, state);
      posecast::fuzzing::Reached("decoded");
      for (size_t b = 1; b < out.buttons.size(); ++b) {
        if (out.buttons[b - 1] >= out.buttons[b]) std::abort();  // ascending, unique
      }
    }
    start = i + 2;
    ++i;
  }
  for (const float a : state.axes) {
    if (!(a >= -1.0f && a <= 1.0f)) std::abort();
  }
  return 0;
}
