// Cost of decoding one input report and applying it to the standard pad, on real recordings
// from ../shared/hid. Run: build/tests/bench/input_decode_bench
#include <benchmark/benchmark.h>

#include <string>

#include "server/input/device_source.h"
#include "server/input/pad_mapping.h"
#include "server/input/protocol_decoders.h"
#include "server/input/replay_track.h"

namespace {

using namespace posecast::input;

void DecodeRecording(benchmark::State& state, const char* file) {
  ReplayTrack track;
  std::string error;
  if (!LoadReplayTrack(std::string(POSECAST_SHARED_DIR) + "/hid/" + file, "", "", track, error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  std::unique_ptr<ReportDecoder> decoder = MakeDecoder(track.device, track.descriptor, error);
  PadMappingSet mappings;
  if (decoder == nullptr || !LoadPadMappings(DefaultPadsFile(), mappings, error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  PadMapper mapper(mappings.Find(track.device));
  DecodedReport out;
  decoder->Reserve(out);
  PadState pad;
  size_t i = 0;
  for (auto _ : state) {
    const ReplayMessage& m = track.messages[i++ % track.messages.size()];
    if (decoder->Decode(m.bytes, out) == DecodeStatus::kOk) mapper.Apply(out, pad);
    benchmark::DoNotOptimize(pad);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_DualSenseUsb64Bytes(benchmark::State& s) { DecodeRecording(s, "dualsense_usb.hidrecord"); }
void BM_XboxSeriesBt(benchmark::State& s) { DecodeRecording(s, "xbox_series_bt_0b13.hidrecord"); }
void BM_PdpRemote(benchmark::State& s) { DecodeRecording(s, "pdp_ps4_media_remote_bt.hidrecord"); }
void BM_Xbox360Usb(benchmark::State& s) { DecodeRecording(s, "xbox360_wired_usb.usbtrace.txt"); }
BENCHMARK(BM_DualSenseUsb64Bytes);
BENCHMARK(BM_XboxSeriesBt);
BENCHMARK(BM_PdpRemote);
BENCHMARK(BM_Xbox360Usb);

}  // namespace

BENCHMARK_MAIN();
