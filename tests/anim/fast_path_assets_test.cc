// The per-tick arithmetic (key poses, InterpolatePoses, fast slerp) against the reference
// arithmetic (SamplingJob / BlendingJob with `reference`: every track by SampleTrack, exact slerp)
// on every shared asset and clip: sampled at 151 times over each clip, and each clip blended 2-way
// (0.65 / 0.35) with the next clip of its rig (itself half a duration later when it is alone),
// then FK and palette. Skins compare their palettes, node rigs their model matrices: the rotation
// parts within 1e-5 rad, and every corner of the rest bounding box (mesh vertices for skins, slot
// positions and mesh vertices for node rigs) moved within 1e-4 * H of the reference, H that
// box's diagonal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "anim/blending_job.h"
#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"
#include "test_support.h"

namespace posecast::anim::import {
namespace {

using ::posecast::testing::SharedDir;

// Rotation angle between the rotation parts of a and b (columns normalised, so scale is left out).
double RotationError(const glm::mat4& a, const glm::mat4& b) {
  double trace = 0.0;
  for (int c = 0; c < 3; ++c) {
    const glm::dvec3 ca = glm::normalize(glm::dvec3(glm::vec3(a[c])));
    const glm::dvec3 cb = glm::normalize(glm::dvec3(glm::vec3(b[c])));
    trace += glm::dot(ca, cb);
  }
  return std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0));
}

struct Box {
  glm::vec3 lo{1e30f}, hi{-1e30f};
  void Add(const glm::vec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  bool empty() const { return lo.x > hi.x; }
  float diagonal() const { return empty() ? 1.0f : std::max(glm::length(hi - lo), 1e-6f); }
  std::vector<glm::vec4> Corners() const {
    std::vector<glm::vec4> corners;
    for (int i = 0; i < 8; ++i) {
      corners.emplace_back(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z, 1.0f);
    }
    return corners;
  }
};

// Evaluates one rig in both arithmetics and keeps the worst differences.
class Comparison {
 public:
  Comparison(const Rig& rig, const Asset& asset) : skeleton_(rig.skeleton) {
    const size_t slots = static_cast<size_t>(skeleton_.num_slots());
    for (auto* pose : {&fast_a_, &fast_b_, &ref_a_, &ref_b_, &fast_, &ref_}) pose->resize(slots);
    fast_models_.resize(slots);
    ref_models_.resize(slots);
    fast_palette_.resize(static_cast<size_t>(skeleton_.num_joints()));
    ref_palette_.resize(fast_palette_.size());
    if (skeleton_.num_joints() > 0 && rig.mesh >= 0) {
      for (const Primitive& p : asset.meshes[static_cast<size_t>(rig.mesh)].primitives) {
        for (const glm::vec3& v : p.positions) box_.Add(v);
      }
    } else {
      // Node rigs: the slots' rest positions and, for scale, every mesh of the file.
      for (const Mesh& mesh : asset.meshes) {
        for (const Primitive& p : mesh.primitives) {
          for (const glm::vec3& v : p.positions) box_.Add(v);
        }
      }
      std::vector<glm::mat4> rest(slots);
      LocalToModelJob fk;
      fk.skeleton = &skeleton_;
      fk.input = skeleton_.rest_pose;
      fk.output = rest;
      EXPECT_TRUE(fk.Run());
      for (const glm::mat4& m : rest) box_.Add(glm::vec3(m[3]));
    }
    corners_ = box_.Corners();
  }

  float size_h() const { return box_.diagonal(); }
  double worst_rotation() const { return worst_rotation_; }
  double worst_vertex() const { return worst_vertex_; }

  // Samples `a` at ta (and blends with `b` at tb when b is set) in both arithmetics, compares.
  void Evaluate(const Clip& a, float ta, const Clip* b, float tb) {
    Sample(a, ta, false, contexts_[0], fast_a_);
    Sample(a, ta, true, contexts_[1], ref_a_);
    std::vector<Transform>* fast = &fast_a_;
    std::vector<Transform>* ref = &ref_a_;
    if (b != nullptr) {
      Sample(*b, tb, false, contexts_[2], fast_b_);
      Sample(*b, tb, true, contexts_[3], ref_b_);
      Blend(fast_a_, fast_b_, false, fast_);
      Blend(ref_a_, ref_b_, true, ref_);
      fast = &fast_;
      ref = &ref_;
    }
    Pose(*fast, fast_models_, fast_palette_);
    Pose(*ref, ref_models_, ref_palette_);
    const bool skinned = !fast_palette_.empty();
    const std::vector<glm::mat4>& f = skinned ? fast_palette_ : fast_models_;
    const std::vector<glm::mat4>& r = skinned ? ref_palette_ : ref_models_;
    for (size_t i = 0; i < f.size(); ++i) {
      worst_rotation_ = std::max(worst_rotation_, RotationError(f[i], r[i]));
      for (const glm::vec4& corner : corners_) {
        worst_vertex_ =
            std::max(worst_vertex_,
                     static_cast<double>(glm::length(glm::vec3(f[i] * corner - r[i] * corner))));
      }
    }
  }

  void Reset(const Clip& a, const Clip* b) {
    contexts_[0].Resize(a.num_tracks());
    contexts_[1].Resize(a.num_tracks());
    contexts_[2].Resize(b != nullptr ? b->num_tracks() : 0);
    contexts_[3].Resize(b != nullptr ? b->num_tracks() : 0);
  }

 private:
  void Sample(const Clip& clip, float t, bool reference, SamplingContext& context,
              std::vector<Transform>& out) {
    SamplingJob job;
    job.skeleton = &skeleton_;
    job.clip = &clip;
    job.time = t;
    job.context = &context;
    job.output = out;
    job.reference = reference;
    ASSERT_TRUE(job.Run());
  }

  void Blend(const std::vector<Transform>& a, const std::vector<Transform>& b, bool reference,
             std::vector<Transform>& out) {
    const BlendLayer layers[2] = {{a, 0.65f, {}, {}}, {b, 0.35f, {}, {}}};
    BlendingJob job;
    job.layers = layers;
    job.rest_pose = skeleton_.rest_pose;
    job.output = out;
    job.reference = reference;
    ASSERT_TRUE(job.Run());
  }

  void Pose(const std::vector<Transform>& locals, std::vector<glm::mat4>& models,
            std::vector<glm::mat4>& palette) {
    LocalToModelJob fk;
    fk.skeleton = &skeleton_;
    fk.input = locals;
    fk.output = models;
    ASSERT_TRUE(fk.Run());
    if (palette.empty()) return;
    PaletteJob job;
    job.skeleton = &skeleton_;
    job.models = models;
    job.palette = palette;
    ASSERT_TRUE(job.Run());
  }

  const Skeleton& skeleton_;
  Box box_;
  std::vector<glm::vec4> corners_;
  SamplingContext contexts_[4];
  std::vector<Transform> fast_a_, fast_b_, ref_a_, ref_b_, fast_, ref_;
  std::vector<glm::mat4> fast_models_, ref_models_, fast_palette_, ref_palette_;
  double worst_rotation_ = 0.0;
  double worst_vertex_ = 0.0;
};

std::vector<std::filesystem::path> SharedAssets() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(SharedDir() / "assets")) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".gltf" || ext == ".glb") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(FastPath, PalettesMatchTheReferenceArithmeticOnEverySharedAssetAndClip) {
  POSECAST_REQUIRE_SHARED("assets");
  int clips_checked = 0, prepared = 0;
  for (const std::filesystem::path& file : SharedAssets()) {
    Asset asset;
    std::string error;
    ASSERT_TRUE(ImportFile(file, &asset, &error)) << error;
    std::vector<const Rig*> rigs;
    for (const Rig& skin : asset.skins) rigs.push_back(&skin);
    if (rigs.empty()) rigs.push_back(&asset.nodes);
    for (const Rig* rig : rigs) {
      Comparison comparison(*rig, asset);
      for (size_t c = 0; c < rig->clips.size(); ++c) {
        const Clip& clip = rig->clips[c];
        if (clip.tracks.empty()) continue;
        ++clips_checked;
        prepared += clip.key_poses.num_keys > 0 ? 1 : 0;
        const bool alone = rig->clips.size() == 1;
        const Clip& other = rig->clips[(c + 1) % rig->clips.size()];
        for (int pass = 0; pass < 2; ++pass) {
          const Clip* b = pass == 0 ? nullptr : &other;
          comparison.Reset(clip, b);
          for (int k = -2; k <= 152; ++k) {  // a little before the start and past the end
            const float t = clip.start_time + clip.duration() * static_cast<float>(k) / 150.0f;
            const float offset = alone ? 0.5f * clip.duration() : 0.0f;
            const float tb = b == nullptr ? 0.0f : WrapTime(t + offset, *b, WrapMode::kLoop);
            comparison.Evaluate(clip, t, b, tb);
          }
        }
      }
      const double h = comparison.size_h();
      std::printf("%s: worst rotation %.3g rad, worst vertex %.3g (%.3g of 1e-4*H, H %.3g)\n",
                  file.filename().c_str(), comparison.worst_rotation(), comparison.worst_vertex(),
                  comparison.worst_vertex() / (1e-4 * h), h);
      EXPECT_LE(comparison.worst_rotation(), 1e-5) << file;
      EXPECT_LE(comparison.worst_vertex(), 1e-4 * h) << file;
    }
  }
  EXPECT_GT(clips_checked, 10);
  EXPECT_GT(prepared, 8) << "the importer prepares LINEAR clips (key poses)";
}

}  // namespace
}  // namespace posecast::anim::import
