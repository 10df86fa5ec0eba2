// Palette codec benchmark. For each asset (CesiumMan, Fox, the default character; RiggedSimple
// and SimpleSkin for bytes only) and encoding:
//   BM_Stream:  bytes per joint per tick over every clip, streamed at 60 Hz for 10 s each with
//               the ack arriving 3 ticks after a frame was sent (counter bytes_per_joint_tick;
//               also max_error_of_bound = max skinned-vertex error / (1e-4 * H)).
//   BM_Encode:  ns per joint to quantise (compact) + write one block against two baselines.
//   BM_QuantizePose / BM_WriteCompactBlock: the per-entity and per-client halves of BM_Encode.
//   BM_QuantizePoses: ns per (entity, joint) to quantise a batch of 1, 4, 8, 16 entities of a rig
//               (range 2: instruction set, 0 the best available, 1 SSE2, 2 AVX2).
//   BM_Decode:  ns per joint to decode that block + rebuild the palette.
//   BM_PoseHistory: one insert and three finds in a 32- or 64-pose history (counter ns_per_tick).
//   BM_SealDatagram / BM_CheckDatagram: the datagram checksum (PROTOCOL.md §8) per datagram of
//               64, 400 and 1200 bytes, sender and receiver side (counter ns_per_datagram).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "anim/default_rig/default_character.h"
#include "protocol/datagram.h"
#include "tests/protocol/asset_rig.h"
#include "tests/protocol/stream_sim.h"
#include "tests/protocol/synthetic_rig.h"

namespace {

using namespace posecast::protocol;
using posecast::protocol::testing::AssetRig;

const char* const kAssets[] = {"CesiumMan", "Fox", "Default", "RiggedSimple", "SimpleSkin"};

AssetRig* Rig(int index) {
  static std::map<int, std::unique_ptr<AssetRig>> rigs;
  auto& slot = rigs[index];
  if (slot) return slot.get();
  slot = std::make_unique<AssetRig>();
  std::string error;
  const std::string dir = std::string(POSECAST_SHARED_DIR) + "/assets/";
  bool ok = false;
  switch (index) {
    case 0:
      ok = slot->LoadFile(dir + "cesium_man.gltf", &error);
      break;
    case 1:
      ok = slot->LoadFile(dir + "Fox.glb", &error);
      break;
    case 2:
      ok = slot->LoadMemory(posecast::default_rig::DefaultCharacterGlb(), "default", &error);
      break;
    case 3:
      ok = slot->LoadFile(dir + "rigged_simple.gltf", &error);
      break;
    case 4:
      ok = slot->LoadFile(dir + "SimpleSkin.gltf", &error);
      break;
  }
  if (!ok) {
    std::fprintf(stderr, "%s: %s\n", kAssets[index], error.c_str());
    slot.reset();
  }
  return slot.get();
}

void BM_Stream(benchmark::State& state) {
  AssetRig* rig = Rig(static_cast<int>(state.range(0)));
  if (rig == nullptr) {
    state.SkipWithError("asset missing");
    return;
  }
  const Encoding encoding = static_cast<Encoding>(state.range(1));
  size_t bytes = 0;
  int frames = 0;
  double max_error = 0.0;
  for (auto _ : state) {
    bytes = 0;
    frames = 0;
    for (int c = 0; c < static_cast<int>(rig->clips().size()); ++c) {
      if (rig->clips()[c].tracks.empty()) continue;
      testing::StreamConfig cfg;
      cfg.encoding = encoding;
      cfg.ticks = 600;
      const double duration = std::max(1e-3, static_cast<double>(rig->clips()[c].duration()));
      auto pose = [&](uint32_t tick, std::vector<glm::mat4>& palette, std::vector<float>& morphs) {
        rig->Palette(c, std::fmod((tick - cfg.first_tick) / 60.0, duration), palette);
        rig->MorphWeights(morphs);
      };
      auto skin = [&](const std::vector<glm::mat4>& palette, std::vector<glm::vec3>& out) {
        rig->Skin(palette, out);
      };
      const auto s = testing::SimulateStream(rig->codec(), pose, skin, cfg);
      bytes += s.bytes_received;
      frames += s.frames_received;
      max_error = std::max(max_error, s.max_vertex_error);
    }
  }
  state.counters["bytes_per_joint_tick"] =
      static_cast<double>(bytes) / (static_cast<double>(frames) * rig->num_joints());
  state.counters["max_error_of_bound"] = max_error / (1e-4 * rig->size_h());
  state.SetLabel(std::string(kAssets[state.range(0)]) +
                 (encoding == Encoding::kRaw ? " raw" : " compact"));
}
BENCHMARK(BM_Stream)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

struct CodecCase {
  AssetRig* rig = nullptr;
  std::vector<glm::mat4> palette, scratch;
  std::vector<float> morphs;
  QuantizedPose b, a, current, staging, previous;
  std::vector<uint8_t> block;
  size_t block_bytes = 0;

  bool Prepare(int index) {
    rig = Rig(index);
    if (rig == nullptr) return false;
    const RigCodec& codec = rig->codec();
    scratch.resize(codec.num_joints());
    for (QuantizedPose* p : {&b, &a, &current, &staging, &previous}) p->Resize(codec);
    block.resize(1 << 16);
    int clip = 0;
    while (clip + 1 < static_cast<int>(rig->clips().size()) && rig->clips()[clip].tracks.empty()) {
      ++clip;
    }
    auto quantize = [&](uint32_t tick, QuantizedPose& out) {
      rig->Palette(clip, std::fmod(tick / 60.0, std::max(1e-3f, rig->clips()[clip].duration())),
                   palette);
      rig->MorphWeights(morphs);
      PoseInput in;
      in.tick = tick;
      in.palette = palette;
      in.morph_weights = morphs;
      QuantizePose(codec, in, nullptr, scratch, out);
    };
    quantize(96, b);
    quantize(97, a);
    quantize(100, current);
    return WriteCompactBlock(codec, 1, current, {&a, &b}, {}, block, block_bytes) ==
           WireError::kNone;
  }
};

void BM_EncodeCompact(benchmark::State& state) {
  CodecCase c;
  if (!c.Prepare(static_cast<int>(state.range(0)))) {
    state.SkipWithError("asset missing");
    return;
  }
  PoseInput in;
  in.tick = 100;
  in.palette = c.palette;
  in.morph_weights = c.morphs;
  for (auto _ : state) {
    QuantizePose(c.rig->codec(), in, &c.a, c.scratch, c.current);
    size_t written = 0;
    WriteCompactBlock(c.rig->codec(), 1, c.current, {&c.a, &c.b}, {}, c.block, written);
    benchmark::DoNotOptimize(written);
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * c.rig->num_joints(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(kAssets[state.range(0)]);
}
BENCHMARK(BM_EncodeCompact)->DenseRange(0, 2);

// The two halves of BM_EncodeCompact: the per-entity-per-tick part (shared by every
// subscriber) and the per-(client, entity) part.
void BM_QuantizePose(benchmark::State& state) {
  CodecCase c;
  if (!c.Prepare(static_cast<int>(state.range(0)))) {
    state.SkipWithError("asset missing");
    return;
  }
  PoseInput in;
  in.tick = 100;
  in.palette = c.palette;
  in.morph_weights = c.morphs;
  for (auto _ : state) {
    benchmark::DoNotOptimize(QuantizePose(c.rig->codec(), in, &c.a, c.scratch, c.current));
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * c.rig->num_joints(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(kAssets[state.range(0)]);
}
BENCHMARK(BM_QuantizePose)->DenseRange(0, 2);

// QuantizePoses over a batch of entities of one rig (each its own pose: the same clip at
// different times, each against its previous tick): what a daemon pays per (entity, joint) when
// it quantises its entities of a rig together. range(1) = batch size.
void BM_QuantizePoses(benchmark::State& state) {
  AssetRig* rig = Rig(static_cast<int>(state.range(0)));
  if (rig == nullptr) {
    state.SkipWithError("asset missing");
    return;
  }
  const RigCodec& codec = rig->codec();
  const int batch = static_cast<int>(state.range(1));
  int clip = 0;
  while (clip + 1 < static_cast<int>(rig->clips().size()) && rig->clips()[clip].tracks.empty()) {
    ++clip;
  }
  const double duration = std::max(1e-3f, rig->clips()[clip].duration());
  struct Entity {
    std::vector<glm::mat4> palette, scratch;
    std::vector<float> morphs;
    QuantizedPose previous, current;
  };
  std::vector<Entity> entities(static_cast<size_t>(batch));
  std::vector<PoseJob> jobs(static_cast<size_t>(batch));
  for (int e = 0; e < batch; ++e) {
    Entity& x = entities[static_cast<size_t>(e)];
    x.scratch.resize(static_cast<size_t>(codec.num_joints()));
    x.previous.Resize(codec);
    x.current.Resize(codec);
    const double t = std::fmod(0.37 * e + 1.0, duration);
    rig->Palette(clip, t - 1.0 / 60.0, x.palette);
    rig->MorphWeights(x.morphs);
    PoseInput in;
    in.palette = x.palette;
    in.morph_weights = x.morphs;
    QuantizePose(codec, in, nullptr, x.scratch, x.previous);
    rig->Palette(clip, t, x.palette);
    PoseJob& job = jobs[static_cast<size_t>(e)];
    job.in.tick = 100;
    job.in.palette = x.palette;
    job.in.morph_weights = x.morphs;
    job.previous = &x.previous;
    job.joint_mesh = x.scratch;
    job.out = &x.current;
  }
  const QuantizeIsa isa = static_cast<QuantizeIsa>(state.range(2));
  if (!QuantizeIsaSupported(isa)) {
    state.SkipWithError("instruction set not supported here");
    return;
  }
  for (auto _ : state) {
    QuantizePoses(codec, jobs, isa);
    benchmark::DoNotOptimize(jobs.data());
  }
  for (const PoseJob& job : jobs) {
    if (job.result != WireError::kNone) state.SkipWithError("pose not representable");
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * batch * codec.num_joints(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  static const char* const kIsa[] = {"", " sse2", " avx2"};
  state.SetLabel(std::string(kAssets[state.range(0)]) + " x" + std::to_string(batch) +
                 kIsa[state.range(2)]);
}
BENCHMARK(BM_QuantizePoses)->ArgsProduct({{0, 1, 2}, {1, 4, 8, 16}, {0}});
BENCHMARK(BM_QuantizePoses)->ArgsProduct({{1}, {1, 8, 16}, {1, 2}});

void BM_WriteCompactBlock(benchmark::State& state) {
  CodecCase c;
  if (!c.Prepare(static_cast<int>(state.range(0)))) {
    state.SkipWithError("asset missing");
    return;
  }
  for (auto _ : state) {
    size_t written = 0;
    WriteCompactBlock(c.rig->codec(), 1, c.current, {&c.a, &c.b}, {}, c.block, written);
    benchmark::DoNotOptimize(written);
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * c.rig->num_joints(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(kAssets[state.range(0)]);
}
BENCHMARK(BM_WriteCompactBlock)->DenseRange(0, 2);

void BM_DecodeCompact(benchmark::State& state) {
  CodecCase c;
  if (!c.Prepare(static_cast<int>(state.range(0)))) {
    state.SkipWithError("asset missing");
    return;
  }
  for (auto _ : state) {
    ByteReader r(std::span<const uint8_t>(c.block.data(), c.block_bytes));
    BlockHeader h;
    ReadBlockHeader(r, h);
    DecodeCompactBlock(c.rig->codec(), h, 100, {&c.a, &c.b}, c.staging);
    ReconstructPalette(c.rig->codec(), c.staging, c.palette, c.scratch);
    benchmark::DoNotOptimize(c.palette.data());
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * c.rig->num_joints(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(kAssets[state.range(0)]);
}
BENCHMARK(BM_DecodeCompact)->DenseRange(0, 2);

void BM_RawRoundTrip(benchmark::State& state) {
  CodecCase c;
  if (!c.Prepare(static_cast<int>(state.range(0)))) {
    state.SkipWithError("asset missing");
    return;
  }
  PoseInput in;
  in.palette = c.palette;
  in.morph_weights = c.morphs;
  std::vector<glm::mat4> out(c.palette.size());
  glm::mat4 model;
  std::vector<float> morphs(c.morphs.size());
  for (auto _ : state) {
    size_t written = 0;
    WriteRawBlock(c.rig->codec(), 1, in, {}, c.block, written);
    ByteReader r(std::span<const uint8_t>(c.block.data(), written));
    BlockHeader h;
    ReadBlockHeader(r, h);
    DecodeRawBlock(c.rig->codec(), h, out, model, morphs);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * c.rig->num_joints(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(kAssets[state.range(0)]);
}
BENCHMARK(BM_RawRoundTrip)->DenseRange(0, 2);

// A daemon's per-entity history (64 poses) as the tick uses it: insert this tick's pose, look up
// the previous tick and a subscriber's two baselines (ns per tick: one insert, three finds).
void BM_PoseHistory(benchmark::State& state) {
  const testing::SyntheticRig* rig = nullptr;
  static const testing::SyntheticRig synthetic = testing::MakeSyntheticRig();
  rig = &synthetic;
  PoseHistory history(rig->codec, static_cast<int>(state.range(0)));
  uint32_t tick = 1000;
  for (int i = 0; i < state.range(0); ++i) history.Insert(tick++);
  for (auto _ : state) {
    QuantizedPose* slot = history.Insert(tick);
    benchmark::DoNotOptimize(slot);
    benchmark::DoNotOptimize(history.Find(tick - 1));
    benchmark::DoNotOptimize(history.Find(tick - 3));
    benchmark::DoNotOptimize(history.Find(tick - 4));
    ++tick;
  }
  state.counters["ns_per_tick"] =
      benchmark::Counter(static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_PoseHistory)->Arg(32)->Arg(64);

// The checksum runs once per datagram on the daemon's network thread (never on the tick).
void BM_SealDatagram(benchmark::State& state) {
  std::vector<uint8_t> d(static_cast<size_t>(state.range(0)), 0x5A);
  DatagramHeader h;
  for (auto _ : state) {
    ++h.sequence;
    benchmark::DoNotOptimize(SealDatagram(h, d));
    benchmark::ClobberMemory();
  }
  state.counters["ns_per_datagram"] =
      benchmark::Counter(static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SealDatagram)->Arg(64)->Arg(400)->Arg(1200);

void BM_CheckDatagram(benchmark::State& state) {
  std::vector<uint8_t> d(static_cast<size_t>(state.range(0)), 0x5A);
  DatagramHeader h;
  SealDatagram(h, d);
  std::span<const uint8_t> payload;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ReadDatagram(d, h, payload));
    benchmark::ClobberMemory();
  }
  state.counters["ns_per_datagram"] =
      benchmark::Counter(static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_CheckDatagram)->Arg(64)->Arg(400)->Arg(1200);

}  // namespace

BENCHMARK_MAIN();
