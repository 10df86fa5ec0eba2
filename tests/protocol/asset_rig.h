// A real asset (imported with anim/import) prepared for codec tests and benchmarks: its palette
// at any clip time through the runtime jobs (sample, FK, palette), its skinned vertices in world
// space (every influence, as renderers skin), and the codec, H and rest mesh matrix the daemon
// serves it with (server/daemon/rig_asset.h BuildSkinCodec: the same code, not a copy).
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"
#include "protocol/rig_codec.h"
#include "server/daemon/rig_asset.h"

namespace posecast::protocol::testing {

class AssetRig {
 public:
  // Loads skin 0 of a file (or of in-memory bytes); false with `error` set on failure.
  bool LoadFile(const std::filesystem::path& path, std::string* error) {
    return anim::import::ImportFile(path, &asset_, error) && Prepare(error);
  }
  bool LoadMemory(std::span<const uint8_t> bytes, const std::string& name, std::string* error) {
    return anim::import::ImportMemory(bytes, name, {}, &asset_, error) && Prepare(error);
  }

  const RigCodec& codec() const { return codec_; }
  const anim::Skeleton& skeleton() const { return rig_->skeleton; }
  const std::vector<anim::Clip>& clips() const { return rig_->clips; }
  float size_h() const { return size_h_; }
  int num_joints() const { return skeleton().num_joints(); }
  const glm::mat4& mesh_world() const { return mesh_world_; }

  // Palette of clip `clip` at t seconds after its start (clamped to its end).
  void Palette(int clip, double t, std::vector<glm::mat4>& palette) {
    const anim::Clip& c = rig_->clips[clip];
    anim::SamplingJob sampling;
    sampling.skeleton = &skeleton();
    sampling.clip = &c;
    sampling.time = std::min(c.start_time + static_cast<float>(t), c.end_time);
    sampling.context = &context_;
    context_.Resize(c.num_tracks());
    sampling.output = locals_;
    sampling.morph_weights = morphs_;
    sampling.Run();
    PaletteFromLocals(palette);
  }

  // Morph weights of the last sampled pose (rest weights before any sampling).
  void MorphWeights(std::vector<float>& out) const { out.assign(morphs_.begin(), morphs_.end()); }

  void RestPalette(std::vector<glm::mat4>& palette) {
    std::copy(skeleton().rest_pose.begin(), skeleton().rest_pose.end(), locals_.begin());
    PaletteFromLocals(palette);
  }

  // World positions of every skinned vertex of the mesh (all primitives, all joint sets).
  void Skin(const std::vector<glm::mat4>& palette, std::vector<glm::vec3>& out) const {
    out.resize(positions_.size());
    for (size_t v = 0; v < positions_.size(); ++v) {
      glm::vec4 sum(0.0f);
      for (size_t k = first_[v]; k < first_[v + 1]; ++k) {
        sum += weights_[k] * (palette[joints_[k]] * glm::vec4(positions_[v], 1.0f));
      }
      out[v] = glm::vec3(mesh_world_ * sum);
    }
  }

 private:
  void PaletteFromLocals(std::vector<glm::mat4>& palette) {
    anim::LocalToModelJob fk;
    fk.skeleton = &skeleton();
    fk.input = locals_;
    fk.output = models_;
    fk.Run();
    palette.resize(static_cast<size_t>(num_joints()));
    anim::PaletteJob pj;
    pj.skeleton = &skeleton();
    pj.models = models_;
    pj.palette = palette;
    pj.Run();
  }

  bool Prepare(std::string* error) {
    if (asset_.skins.empty()) {
      *error = "asset has no skin";
      return false;
    }
    rig_ = &asset_.skins[0];
    const anim::Skeleton& sk = rig_->skeleton;
    locals_.resize(static_cast<size_t>(sk.num_slots()));
    models_.resize(static_cast<size_t>(sk.num_slots()));
    morphs_.resize(static_cast<size_t>(sk.num_morph_weights()));
    std::copy(sk.rest_morph_weights.begin(), sk.rest_morph_weights.end(), morphs_.begin());
    // Vertices: every primitive of the skinned mesh, every influence with weight > 0.
    first_.assign(1, 0);
    if (rig_->mesh >= 0) {
      for (const auto& prim : asset_.meshes[rig_->mesh].primitives) {
        for (size_t v = 0; v < prim.positions.size(); ++v) {
          if (prim.joints.empty()) continue;  // not skinned
          positions_.push_back(prim.positions[v]);
          for (size_t set = 0; set < prim.joints.size(); ++set) {
            for (int k = 0; k < 4; ++k) {
              if (prim.weights[set][v][k] > 0.0f) {
                joints_.push_back(static_cast<uint16_t>(prim.joints[set][v][k]));
                weights_.push_back(prim.weights[set][v][k]);
              }
            }
          }
          first_.push_back(joints_.size());
        }
      }
    }
    daemon::SkinCodec built;
    if (!daemon::BuildSkinCodec(asset_, "asset", &built, error)) return false;
    codec_ = std::move(built.codec);
    size_h_ = built.size_h;
    mesh_world_ = built.mesh_world;
    locals_.assign(sk.rest_pose.begin(), sk.rest_pose.end());
    return true;
  }

  anim::import::Asset asset_;
  const anim::import::Rig* rig_ = nullptr;
  RigCodec codec_;
  float size_h_ = 0.0f;
  glm::mat4 mesh_world_{1.0f};
  anim::SamplingContext context_;
  std::vector<anim::Transform> locals_;
  std::vector<glm::mat4> models_;
  std::vector<float> morphs_;
  std::vector<glm::vec3> positions_;
  std::vector<size_t> first_;
  std::vector<uint16_t> joints_;
  std::vector<float> weights_;
};

}  // namespace posecast::protocol::testing
