// Fuzzes the glTF importer from memory: the input as given (.glb when it starts with the
// "glTF" magic, else .gltf JSON), then the same bytes wrapped as the JSON chunk of a GLB with a
// small BIN chunk. Whatever imports is then sampled, posed and skinned through the runtime jobs,
// so imported data can never break their preconditions.
//
// Seed corpus (corpus/fuzz_gltf/): small_skin.* and broken_* are generated for this target;
// simple_skin.gltf is SimpleSkin (Khronos glTF tutorial, CC0), box_animated.gltf is BoxAnimated
// (Khronos sample, CC BY 4.0, Cesium), interpolation_test_embedded.gltf is InterpolationTest
// (Khronos sample, CC0) with its .bin embedded as a data URI and its image removed.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"

namespace {

void Exercise(const posecast::anim::import::Asset& asset) {
  using namespace posecast::anim;
  std::vector<const import::Rig*> rigs;
  for (const import::Rig& rig : asset.skins) rigs.push_back(&rig);
  rigs.push_back(&asset.nodes);
  for (const import::Rig* rig : rigs) {
    const Skeleton& s = rig->skeleton;
    std::vector<Transform> locals(static_cast<size_t>(s.num_slots()));
    std::vector<glm::mat4> models(locals.size());
    std::vector<glm::mat4> palette(static_cast<size_t>(s.num_joints()));
    std::vector<float> weights(static_cast<size_t>(s.num_morph_weights()));
    for (const Clip& clip : rig->clips) {
      SamplingContext context;
      context.Resize(clip.num_tracks());
      for (float t : {clip.start_time - 1.0f, clip.start_time, 0.5f * (clip.start_time + clip.end_time),
                      clip.end_time, clip.end_time + 1.0f}) {
        SamplingJob sampling;
        sampling.skeleton = &s;
        sampling.clip = &clip;
        sampling.time = t;
        sampling.context = &context;
        sampling.output = locals;
        sampling.morph_weights = weights;
        LocalToModelJob fk;
        fk.skeleton = &s;
        fk.input = locals;
        fk.output = models;
        PaletteJob pal;
        pal.skeleton = &s;
        pal.models = models;
        pal.palette = palette;
        // Palette may refuse a singular mesh node matrix; that is a result, not a crash.
        if (sampling.Run() && fk.Run()) pal.Run();
      }
    }
  }
}

void Import(const uint8_t* data, size_t size, const char* name) {
  posecast::anim::import::Asset asset;
  std::string error;
  if (posecast::anim::import::ImportMemory(std::span<const uint8_t>(data, size), name, {}, &asset,
                                           &error)) {
    Exercise(asset);
  }
}

void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<uint8_t>(v >> (8 * i)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Import(data, size, "fuzz.gltf");
  if (size > (1u << 24)) return 0;
  // The same bytes as a GLB JSON chunk, with a 64-byte BIN chunk of a counting pattern.
  const uint32_t json_padded = static_cast<uint32_t>((size + 3) & ~size_t{3});
  std::vector<uint8_t> glb;
  PutU32(&glb, 0x46546C67);
  PutU32(&glb, 2);
  PutU32(&glb, 12 + 8 + json_padded + 8 + 64);
  PutU32(&glb, json_padded);
  PutU32(&glb, 0x4E4F534A);
  glb.insert(glb.end(), data, data + size);
  glb.resize(20 + json_padded, ' ');
  PutU32(&glb, 64);
  PutU32(&glb, 0x004E4942);
  for (int i = 0; i < 64; ++i) glb.push_back(static_cast<uint8_t>(i * 4));
  Import(glb.data(), glb.size(), "fuzz.glb");
  return 0;
}
