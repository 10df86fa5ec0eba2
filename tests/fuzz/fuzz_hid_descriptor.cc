// Fuzzes ParseHidDescriptor and HidReportDecoder construction; decodes reports made of the
// input's own bytes for every declared input report. Must never crash, hang or read out of
// bounds; a decode of a report of the declared length must succeed. Stages (fuzz_reach.h):
// "parsed" (a descriptor), "decoder" (a decoder for it), "decoded" (a report decoded).
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "server/input/hid_descriptor.h"
#include "server/input/hid_report_decoder.h"
#include "tests/fuzz/fuzz_reach.h"

using namespace posecast::input;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  HidDescriptor descriptor;
  std::string error;
  if (!ParseHidDescriptor(bytes, descriptor, error)) {
    if (error.empty()) std::abort();  // a failure always says why
    return 0;
  }
  posecast::fuzzing::Reached("parsed");
  std::unique_ptr<HidReportDecoder> decoder = HidReportDecoder::Create(descriptor, error);
  if (decoder == nullptr) return 0;
  posecast::fuzzing::Reached("decoder");
  DecodedReport out;
  decoder->Reserve(out);
  for (const HidReportDecoder::Report& report : decoder->reports()) {
    if (report.wire_bytes > 4096) continue;
    std::vector<uint8_t> buffer(report.wire_bytes);
    for (size_t i = 0; i < buffer.size(); ++i) buffer[i] = size ? data[i % size] : 0;
    if (decoder->uses_report_ids() && !buffer.empty()) buffer[0] = report.id;
    const DecodeStatus full = decoder->Decode(buffer, out);
    if (!buffer.empty() && full != DecodeStatus::kOk) std::abort();
    if (full == DecodeStatus::kOk) posecast::fuzzing::Reached("decoded");
    for (const AxisValue& a : out.axes) {
      if (!(a.value >= -1.0 && a.value <= 1.0)) std::abort();
    }
    for (const HatValue& h : out.hats) {
      if (h.direction < -1 || h.direction > 7) std::abort();
    }
    if (!buffer.empty()) {
      decoder->Decode(std::span(buffer).first(buffer.size() - 1), out);
      buffer[0] ^= 0x5a;
      decoder->Decode(buffer, out);
    }
  }
  return 0;
}
