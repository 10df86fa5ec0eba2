// Fuzzes the glTF importer from memory: the input as given (.glb when it starts with the
// "glTF" magic, else .gltf JSON), then the same bytes wrapped as the JSON chunk of a GLB with a
// small BIN chunk. Whatever imports is then sampled, posed and skinned through the runtime jobs,
// so imported data can never break their preconditions: on an accepted asset every sampling and
// FK Run() returns true, the poses, palettes and skinned vertices are finite (a palette may be
// refused for a singular mesh node matrix: a result, not a failure), and every skin's mesh loads
// for skinning with the palette it gets. Stages (fuzz_reach.h): "imported", "sampled", "skinned".
//
// Seed corpus (corpus/fuzz_gltf/): small_skin.* and broken_* are generated for this target;
// simple_skin.gltf is SimpleSkin (Khronos glTF tutorial, CC0), box_animated.gltf is BoxAnimated
// (Khronos sample, CC BY 4.0, Cesium), interpolation_test_embedded.gltf is InterpolationTest
// (Khronos sample, CC0) with its .bin embedded as a data URI and its image removed.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"
#include "client/skinning/mesh_asset.h"
#include "client/skinning/skinning.h"
#include "tests/fuzz/fuzz_reach.h"

namespace {

using posecast::fuzzing::Reached;

bool Finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
bool Finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}
bool Finite(const posecast::anim::Transform& t) {
  return Finite(t.translation) && Finite(t.scale) && std::isfinite(t.rotation.x) &&
         std::isfinite(t.rotation.y) && std::isfinite(t.rotation.z) && std::isfinite(t.rotation.w);
}

// Skins the mesh of skin `skin` with `palette`; the palette fits the mesh the importer accepted.
void Skin(std::span<const uint8_t> bytes, const char* name, int skin,
          std::span<const glm::mat4> palette) {
  using namespace posecast::skinning;
  MeshAsset mesh;
  std::string error;
  if (!LoadMeshAsset(bytes, name, skin, &mesh, &error)) return;  // a skin without a mesh
  if (mesh.num_joints != static_cast<int>(palette.size())) __builtin_trap();
  SkinningScratch scratch;
  scratch.Resize(static_cast<int>(palette.size()));
  std::vector<glm::vec3> positions(static_cast<size_t>(mesh.mesh.num_vertices()));
  SkinningJob job;
  job.mesh = &mesh.mesh;
  job.palette = palette;
  job.scratch = &scratch;
  job.positions = positions;
  if (!job.Run()) __builtin_trap();  // a finite palette of the right length always skins
  for (const glm::vec3& p : positions) {
    if (!Finite(p)) __builtin_trap();
  }
  Reached("skinned");
}

void Exercise(const posecast::anim::import::Asset& asset, std::span<const uint8_t> bytes,
              const char* name) {
  using namespace posecast::anim;
  std::vector<const import::Rig*> rigs;
  for (const import::Rig& rig : asset.skins) rigs.push_back(&rig);
  rigs.push_back(&asset.nodes);
  for (size_t k = 0; k < rigs.size(); ++k) {
    const import::Rig& rig = *rigs[k];
    const bool skinned = k < asset.skins.size();
    const Skeleton& s = rig.skeleton;
    std::vector<Transform> locals(static_cast<size_t>(s.num_slots()));
    std::vector<glm::mat4> models(locals.size());
    std::vector<glm::mat4> palette(static_cast<size_t>(s.num_joints()));
    std::vector<float> weights(static_cast<size_t>(s.num_morph_weights()));
    bool skinned_once = false;
    for (const Clip& clip : rig.clips) {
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
        if (!std::isfinite(t)) continue;  // clip times at the float limit: nothing to sample
        if (!sampling.Run() || !fk.Run()) __builtin_trap();
        for (const Transform& l : locals) {
          if (!Finite(l)) __builtin_trap();
        }
        for (float w : weights) {
          if (!std::isfinite(w)) __builtin_trap();
        }
        Reached("sampled");
        for (const glm::mat4& m : models) {
          if (!Finite(m)) __builtin_trap();
        }
        if (!pal.Run()) continue;  // a singular mesh node matrix is refused: a result
        for (const glm::mat4& m : palette) {
          if (!Finite(m)) __builtin_trap();
        }
        if (skinned && !skinned_once) {
          Skin(bytes, name, static_cast<int>(k), palette);
          skinned_once = true;
        }
      }
    }
  }
}

void Import(const uint8_t* data, size_t size, const char* name) {
  posecast::anim::import::Asset asset;
  std::string error;
  const std::span<const uint8_t> bytes(data, size);
  if (posecast::anim::import::ImportMemory(bytes, name, {}, &asset, &error)) {
    Reached("imported");
    Exercise(asset, bytes, name);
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
