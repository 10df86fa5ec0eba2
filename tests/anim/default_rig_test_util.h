// Helpers shared by the default-character tests: load the embedded GLB through the real
// importer, evaluate poses with the runtime jobs, read the GLB's JSON chunk, run the CLI.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include <sys/wait.h>

#include "anim/default_rig/default_character.h"
#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"

namespace posecast::testing {

inline const anim::import::Asset& DefaultAsset() {
  static const anim::import::Asset asset = [] {
    anim::import::Asset a;
    std::string error;
    const bool ok =
        anim::import::ImportMemory(default_rig::DefaultCharacterGlb(), "default", {}, &a, &error);
    EXPECT_TRUE(ok) << error;
    return a;
  }();
  return asset;
}

inline const anim::import::Rig& DefaultRig() { return DefaultAsset().skins.at(0); }

inline const anim::import::Primitive& DefaultPrimitive() {
  return DefaultAsset().meshes.at(static_cast<size_t>(DefaultRig().mesh)).primitives.at(0);
}

// The GLB's JSON chunk, parsed (the header and chunk layout are checked on the way).
inline nlohmann::json GlbJson(std::span<const uint8_t> glb) {
  auto u32 = [&](size_t at) {
    return uint32_t{glb[at]} | uint32_t{glb[at + 1]} << 8 | uint32_t{glb[at + 2]} << 16 |
           uint32_t{glb[at + 3]} << 24;
  };
  if (glb.size() < 20 || u32(0) != 0x46546C67 || u32(4) != 2 || u32(8) != glb.size() ||
      u32(16) != 0x4E4F534A || 20 + size_t{u32(12)} > glb.size()) {
    ADD_FAILURE() << "not a GLB 2.0 with a leading JSON chunk";
    return nlohmann::json::object();
  }
  const char* text = reinterpret_cast<const char*>(glb.data() + 20);
  return nlohmann::json::parse(text, text + u32(12));
}

inline int SlotOf(const anim::Skeleton& s, const std::string& name) {
  for (int i = 0; i < s.num_slots(); ++i) {
    if (s.names[static_cast<size_t>(i)] == name) return i;
  }
  ADD_FAILURE() << "no slot named " << name;
  return 0;
}

inline int ClipIndex(const anim::import::Rig& rig, const std::string& name) {
  for (size_t i = 0; i < rig.clips.size(); ++i) {
    if (rig.clips[i].name == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no clip named " << name;
  return 0;
}

// Evaluates one rig through SamplingJob -> LocalToModelJob -> PaletteJob.
class RigEvaluator {
 public:
  explicit RigEvaluator(const anim::import::Rig& rig, const anim::import::Primitive& primitive)
      : rig_(rig), primitive_(primitive) {
    const size_t slots = static_cast<size_t>(rig.skeleton.num_slots());
    locals_.resize(slots);
    models_.resize(slots);
    palette_.resize(static_cast<size_t>(rig.skeleton.num_joints()));
    morph_.resize(static_cast<size_t>(rig.skeleton.num_morph_weights()));
  }

  // Rest (bind) pose: the nodes' own TRS, no clip.
  void EvaluateRest() {
    std::copy(rig_.skeleton.rest_pose.begin(), rig_.skeleton.rest_pose.end(), locals_.begin());
    std::copy(rig_.skeleton.rest_morph_weights.begin(), rig_.skeleton.rest_morph_weights.end(),
              morph_.begin());
    Finish();
  }

  void Evaluate(const anim::Clip& clip, float t) {
    if (context_clip_ != &clip) {
      context_.Resize(clip.num_tracks());
      context_clip_ = &clip;
    }
    anim::SamplingJob sampling;
    sampling.skeleton = &rig_.skeleton;
    sampling.clip = &clip;
    sampling.time = t;
    sampling.context = &context_;
    sampling.output = locals_;
    sampling.morph_weights = morph_;
    ASSERT_TRUE(sampling.Run());
    Finish();
  }

  glm::vec3 Position(int slot) const { return glm::vec3(models_[static_cast<size_t>(slot)][3]); }
  const std::vector<glm::mat4>& models() const { return models_; }
  const std::vector<anim::Transform>& locals() const { return locals_; }
  const std::vector<float>& morph_weights() const { return morph_; }

  // Skinned vertex positions (morph targets first, then sum of w * palette * v), in double.
  std::vector<glm::dvec3> Skin() const {
    std::vector<glm::dvec3> out(primitive_.positions.size());
    for (size_t v = 0; v < out.size(); ++v) {
      glm::vec3 p = primitive_.positions[v];
      for (size_t k = 0; k < primitive_.target_positions.size() && k < morph_.size(); ++k) {
        if (!primitive_.target_positions[k].empty()) {
          p += morph_[k] * primitive_.target_positions[k][v];
        }
      }
      glm::dvec3 sum(0.0);
      for (size_t set = 0; set < primitive_.joints.size(); ++set) {
        for (int i = 0; i < 4; ++i) {
          const double w = primitive_.weights[set][v][i];
          if (w == 0.0) continue;
          sum += w * glm::dvec3(palette_[primitive_.joints[set][v][i]] * glm::vec4(p, 1.0f));
        }
      }
      out[v] = sum;
    }
    return out;
  }

 private:
  void Finish() {
    anim::LocalToModelJob fk;
    fk.skeleton = &rig_.skeleton;
    fk.input = locals_;
    fk.output = models_;
    ASSERT_TRUE(fk.Run());
    anim::PaletteJob palette;
    palette.skeleton = &rig_.skeleton;
    palette.models = models_;
    palette.palette = palette_;
    ASSERT_TRUE(palette.Run());
  }

  const anim::import::Rig& rig_;
  const anim::import::Primitive& primitive_;
  std::vector<anim::Transform> locals_;
  std::vector<glm::mat4> models_;
  std::vector<glm::mat4> palette_;
  std::vector<float> morph_;
  anim::SamplingContext context_;
  const anim::Clip* context_clip_ = nullptr;
};

// H: diagonal of the world bounding box of the rest-pose skinned vertices.
inline double RigSize(const std::vector<glm::dvec3>& skinned) {
  glm::dvec3 lo(std::numeric_limits<double>::max()), hi(std::numeric_limits<double>::lowest());
  for (const glm::dvec3& p : skinned) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  return glm::length(hi - lo);
}

// Runs a shell command; returns its exit status and stdout.
inline int RunCommand(const std::string& command, std::string* out) {
  std::FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buffer;
  size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) out->append(buffer.data(), n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace posecast::testing
