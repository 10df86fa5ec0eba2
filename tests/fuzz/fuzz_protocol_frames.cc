// Fuzzes the frame-body parser and the raw and compact block decoders against a fixed rig with
// four held baselines (fuzz_protocol_fixture.h). Decoded palettes must be finite. Stages: those
// of fuzz_protocol_fixture.h ("frame", "raw_block", "compact_block", "palette").
#include <cstddef>
#include <cstdint>

#include "tests/fuzz/fuzz_protocol_fixture.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static posecast::protocol::fuzzing::Receiver receiver;
  receiver.DecodeFrame(std::span<const uint8_t>(data, size));
  return 0;
}
