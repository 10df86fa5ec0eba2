// Costs of the one crypto wrapper (protocol/crypto.h): see crypto.cmake for the command.
#include <benchmark/benchmark.h>

#include <array>
#include <cstdint>
#include <vector>

#include "anim/default_rig/default_character.h"
#include "protocol/crypto.h"

namespace {

using posecast::protocol::HmacSha256;
using posecast::protocol::Sha256;

// A 32-byte secret and the 28-byte address-token message of server/daemon/udp_transport.cc.
void BM_HmacSha256AddressToken(benchmark::State& state) {
  std::array<uint8_t, 32> key{};
  for (size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(i * 37 + 11);
  std::array<uint8_t, 28> message{};
  uint64_t n = 0;
  for (auto _ : state) {
    message[1] = static_cast<uint8_t>(++n);
    benchmark::DoNotOptimize(HmacSha256(key, message));
  }
}
BENCHMARK(BM_HmacSha256AddressToken);

void BM_Sha256DefaultCharacter(benchmark::State& state) {
  const std::vector<uint8_t>& glb = posecast::default_rig::DefaultCharacterGlb();
  for (auto _ : state) benchmark::DoNotOptimize(Sha256(glb));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * glb.size()));
}
BENCHMARK(BM_Sha256DefaultCharacter);

}  // namespace

BENCHMARK_MAIN();
