// VMC input on arbitrary bytes: a datagram is read (liblo), decoded into bone, root and blend
// values, retargeted into joint overrides and morph weights and applied to a default-graph
// instance, which then evaluates. Never a crash, never a non-finite pose or morph weight.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "server/vmc/humanoid_rig.h"
#include "server/vmc/marionette.h"
#include "tests/fuzz/fuzz_reach.h"

namespace {

using namespace posecast;

struct Sink final : vmc::MarionetteSink {
  graph::GraphInstance* instance = nullptr;
  std::vector<float> morphs;
  void SetOverride(int slot, const graph::JointOverride& o) override {
    if (instance->SetJointOverride(slot, o) == graph::SetStatus::kUnknown) std::abort();
    posecast::fuzzing::Reached("bone");
  }
  void ClearOverride(int slot) override { instance->ClearJointOverride(slot); }
  void SetMorph(int index, float w) override {
    if (index < 0 || static_cast<size_t>(index) >= morphs.size() || !std::isfinite(w)) std::abort();
    morphs[static_cast<size_t>(index)] = w;
    posecast::fuzzing::Reached("blend");
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::shared_ptr<const graph::GraphDef> def =
      graph::LoadGraphWithRig(graph::DefaultGraphToml(), "default.graph.toml", ".", "").graph;
  static const vmc::HumanoidRig rig = [] {
    vmc::HumanoidRig r;
    std::string error;
    if (def == nullptr ||
        !vmc::HumanoidRig::Build(def->rig->skeleton, vmc::DefaultCharacterMap(def->rig->skeleton),
                                 &r, &error)) {
      std::abort();
    }
    return r;
  }();
  vmc::SourceAddress loopback;
  vmc::SourceAddress::Parse("127.0.0.1", &loopback);
  vmc::MarionetteDecoder decoder({"breathe"}, vmc::SourceFilter(), nullptr);
  vmc::MarionetteInput in = decoder.MakeInput();
  // The datagram twice, a tick apart, then silence through the hold and the fade.
  const std::span<const uint8_t> datagram(data, size);
  if (!decoder.Receive(datagram, loopback, 1'000'000, in)) std::abort();
  graph::GraphInstance instance(def);
  Sink sink;
  sink.instance = &instance;
  sink.morphs = def->rig->skeleton.rest_morph_weights;
  vmc::MarionetteOptions options;
  options.mask = vmc::MarionetteOptions::MaskAll();
  vmc::MarionetteDriver driver(rig, options, def->rig->skeleton.rest_morph_weights);
  const int64_t times[] = {1'000'000, 17'000'000, 2'300'000'000, 2'700'000'000};
  for (int64_t now : times) {
    if (now == 17'000'000) decoder.Receive(datagram, loopback, now, in);
    driver.Apply(in, now, sink);
    instance.Advance(1);
    for (const anim::Transform& t : instance.local_pose()) {
      if (!std::isfinite(t.rotation.w) || !std::isfinite(t.rotation.x) ||
          !std::isfinite(t.translation.x) || !std::isfinite(t.translation.y) ||
          !std::isfinite(t.translation.z)) {
        std::abort();
      }
    }
  }
  return 0;
}
