// Test-side posing: palettes computed here with the anim library (the viewer itself never
// animates), for a rig loaded from a shared asset or the embedded default character.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"
#include "anim/default_rig/default_character.h"
#include "client/skinning/mesh_asset.h"

namespace posecast::testing {

struct PosedRig {
  anim::import::Asset asset;
  skinning::MeshAsset mesh;
  std::vector<glm::mat4> palette;
  std::vector<float> morph_weights;
  glm::mat4 model{1.0f};  // world(meshNode): mesh-local to world
};

// file: a path, or "default". Samples clip `clip` (index) of skin 0 at time t.
inline ::testing::AssertionResult PoseRig(const std::string& file, int clip, float t, PosedRig* out) {
  std::string error;
  if (file == "default") {
    const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
    if (!anim::import::ImportMemory(glb, "default", {}, &out->asset, &error) ||
        !skinning::LoadMeshAsset(glb, "default", 0, &out->mesh, &error)) {
      return ::testing::AssertionFailure() << error;
    }
  } else if (!anim::import::ImportFile(file, &out->asset, &error) ||
             !skinning::LoadMeshAssetFile(file, 0, &out->mesh, &error)) {
    return ::testing::AssertionFailure() << error;
  }
  const anim::import::Rig& rig = out->asset.skins.at(0);
  const anim::Skeleton& s = rig.skeleton;
  const anim::Clip& c = rig.clips.at(static_cast<size_t>(clip));
  std::vector<anim::Transform> locals(static_cast<size_t>(s.num_slots()));
  std::vector<glm::mat4> models(locals.size());
  out->morph_weights.assign(static_cast<size_t>(s.num_morph_weights()), 0.0f);
  out->palette.assign(static_cast<size_t>(s.num_joints()), glm::mat4(1.0f));
  anim::SamplingContext context;
  context.Resize(c.num_tracks());
  anim::SamplingJob sampling;
  sampling.skeleton = &s;
  sampling.clip = &c;
  sampling.time = t;
  sampling.context = &context;
  sampling.output = locals;
  sampling.morph_weights = out->morph_weights;
  anim::LocalToModelJob fk;
  fk.skeleton = &s;
  fk.input = locals;
  fk.output = models;
  anim::PaletteJob palette;
  palette.skeleton = &s;
  palette.models = models;
  palette.palette = out->palette;
  if (!sampling.Run() || !fk.Run() || !palette.Run()) {
    return ::testing::AssertionFailure() << "posing " << file << " failed";
  }
  out->model = s.mesh_slot == anim::kNoParent ? glm::mat4(1.0f)
                                              : models[static_cast<size_t>(s.mesh_slot)];
  return ::testing::AssertionSuccess();
}

}  // namespace posecast::testing
