// QuantizePose / QuantizePoses (protocol/quantize.cc) on every shared skinned asset, the default
// character and the synthetic rig:
// - what the encoder checked is what a decoder shows: its joint_mesh output equals, joint for
//   joint, ReconstructPalette's rebuild of the integers it wrote;
// - every joint meets its bound |dT| + sigma_max(dA) * lever <= tolerance, with sigma_max
//   computed here independently (Jacobi, double precision);
// - results are the same bit for bit one entity at a time and in batches of any size, and on
//   SSE2 and AVX2;
// - a pose compact cannot carry (NaN, infinity, shear, degenerate scale, translation out of the
//   integer range) is refused as kNotRepresentable, and only that entity of a batch is.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "anim/default_rig/default_character.h"
#include "protocol/palette_codec.h"
#include "tests/protocol/asset_rig.h"
#include "tests/protocol/synthetic_rig.h"
#include "tests/test_support.h"

namespace posecast::protocol {
namespace {

// Largest eigenvalue of a symmetric 3x3 matrix (cyclic Jacobi rotations).
double LargestEigenvalue(double a[3][3]) {
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = 0.0;
    for (int p = 0; p < 3; ++p) {
      for (int q = p + 1; q < 3; ++q) off += a[p][q] * a[p][q];
    }
    if (off < 1e-300) break;
    for (int p = 0; p < 3; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t =
            (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; ++k) {  // columns p, q
          const double kp = a[k][p], kq = a[k][q];
          a[k][p] = c * kp - s * kq;
          a[k][q] = s * kp + c * kq;
        }
        for (int k = 0; k < 3; ++k) {  // rows p, q
          const double pk = a[p][k], qk = a[q][k];
          a[p][k] = c * pk - s * qk;
          a[q][k] = s * pk + c * qk;
        }
      }
    }
  }
  return std::max({a[0][0], a[1][1], a[2][2]});
}

// |dT| + sigma_max(dA) * lever of a rebuilt joint against the exact one, in double.
double JointError(const glm::mat4& rebuilt, const glm::mat4& exact, double lever) {
  double d[3][3], b[3][3];
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) d[r][c] = static_cast<double>(rebuilt[c][r]) - exact[c][r];
  }
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) b[i][k] = d[0][i] * d[0][k] + d[1][i] * d[1][k] + d[2][i] * d[2][k];
  }
  double t = 0.0;
  for (int r = 0; r < 3; ++r) {
    const double dt = static_cast<double>(rebuilt[3][r]) - exact[3][r];
    t += dt * dt;
  }
  return std::sqrt(t) + std::sqrt(std::max(0.0, LargestEigenvalue(b))) * lever;
}

// Poses of one rig: `Palette(k, out)` is the k-th pose of a sequence in which consecutive poses
// are consecutive 60 Hz ticks (so the previous pose steers the next, as in a stream).
struct RigCase {
  std::string name;
  const RigCodec* codec = nullptr;
  std::function<void(int, std::vector<glm::mat4>&)> palette;
  std::vector<float> morphs;
  bool may_refuse = false;  // steps too coarse for some poses: those are refused
};

std::vector<RigCase> Rigs() {
  static std::map<std::string, std::unique_ptr<testing::AssetRig>> assets;
  static testing::SyntheticRig synthetic = testing::MakeSyntheticRig();
  std::vector<RigCase> rigs;
  RigCase s;
  s.name = "synthetic";
  s.codec = &synthetic.codec;
  s.palette = [](int k, std::vector<glm::mat4>& out) { synthetic.Palette(k / 60.0, out); };
  rigs.push_back(s);
  // The same rig with steps twice too coarse: many nearest lattice points miss the bound, so
  // the scalar path's neighbour search runs (and sometimes fails: the pose is refused).
  static RigCodec coarse = [] {
    RigCodec c = synthetic.codec;
    for (float& step : c.rotation_steps) step *= 2.0f;
    for (float& step : c.translation_steps) step *= 2.0f;
    c.Finalize();
    return c;
  }();
  s.name = "synthetic, coarse steps";
  s.codec = &coarse;
  s.may_refuse = true;
  rigs.push_back(s);
  const std::pair<const char*, const char*> files[] = {{"CesiumMan", "cesium_man.gltf"},
                                                       {"Fox", "Fox.glb"},
                                                       {"RiggedSimple", "rigged_simple.gltf"},
                                                       {"SimpleSkin", "SimpleSkin.gltf"},
                                                       {"Default", nullptr}};
  for (const auto& [name, file] : files) {
    auto& slot = assets[name];
    if (!slot) {
      auto rig = std::make_unique<testing::AssetRig>();
      std::string error;
      const bool ok = file == nullptr
                          ? rig->LoadMemory(default_rig::DefaultCharacterGlb(), "default", &error)
                          : rig->LoadFile(posecast::testing::SharedDir() / "assets" / file, &error);
      if (!ok) continue;  // shared assets missing: the asset codec test reports it
      slot = std::move(rig);
    }
    testing::AssetRig* rig = slot.get();
    RigCase c;
    c.name = name;
    c.codec = &rig->codec();
    // Every clip in turn, 40 ticks each.
    c.palette = [rig](int k, std::vector<glm::mat4>& out) {
      std::vector<int> clips;
      for (int i = 0; i < static_cast<int>(rig->clips().size()); ++i) {
        if (!rig->clips()[i].tracks.empty()) clips.push_back(i);
      }
      if (clips.empty()) {
        rig->RestPalette(out);
        return;
      }
      const int clip = clips[static_cast<size_t>(k / 40) % clips.size()];
      const double duration = std::max(1e-3f, rig->clips()[clip].duration());
      rig->Palette(clip, std::fmod((k % 40) / 60.0 + 0.1 * (k / 40), duration), out);
    };
    rig->MorphWeights(c.morphs);
    c.morphs.resize(static_cast<size_t>(rig->codec().num_morph_weights));
    rigs.push_back(c);
  }
  return rigs;
}

// One entity: its poses, scratch and results.
struct Entity {
  std::vector<glm::mat4> palette, mesh;
  QuantizedPose previous, out;
  bool has_previous = false;
};

// Quantises pose `first + e` for each entity e of `entities` (batch when batch > 1, else one call
// each) with `isa`; returns the results.
std::vector<WireError> Quantize(const RigCase& rig, std::vector<Entity>& entities, int first,
                                size_t batch, QuantizeIsa isa) {
  std::vector<PoseJob> jobs(entities.size());
  for (size_t e = 0; e < entities.size(); ++e) {
    Entity& x = entities[e];
    rig.palette(first + static_cast<int>(e), x.palette);
    x.mesh.resize(x.palette.size());
    jobs[e].in.tick = static_cast<uint32_t>(first);
    jobs[e].in.palette = x.palette;
    jobs[e].in.morph_weights = rig.morphs;
    jobs[e].previous = x.has_previous ? &x.previous : nullptr;
    jobs[e].joint_mesh = x.mesh;
    jobs[e].out = &x.out;
  }
  for (size_t e = 0; e < jobs.size(); e += batch) {
    QuantizePoses(*rig.codec, std::span<PoseJob>(jobs).subspan(e, std::min(batch, jobs.size() - e)),
                  isa);
  }
  std::vector<WireError> results;
  for (const PoseJob& job : jobs) results.push_back(job.result);
  return results;
}

std::vector<Entity> MakeEntities(const RigCodec& codec, size_t count) {
  std::vector<Entity> entities(count);
  for (Entity& e : entities) {
    e.previous.Resize(codec);
    e.out.Resize(codec);
  }
  return entities;
}

TEST(QuantizePoses, WhatIsCheckedIsWhatTheDecoderRebuildsAndEveryJointMeetsItsBound) {
  for (const RigCase& rig : Rigs()) {
    SCOPED_TRACE(rig.name);
    const RigCodec& codec = *rig.codec;
    const int n = codec.num_joints();
    std::vector<Entity> entities = MakeEntities(codec, 5);
    std::vector<glm::mat4> palette(n), mesh(n);
    double worst = 0.0;
    int accepted = 0;
    for (int tick = 0; tick < 120; ++tick) {
      const std::vector<WireError> results =
          Quantize(rig, entities, tick, entities.size(), QuantizeIsa::kBest);
      for (size_t e = 0; e < entities.size(); ++e) {
        Entity& x = entities[e];
        if (rig.may_refuse && results[e] == WireError::kNotRepresentable) {
          x.has_previous = false;
          continue;
        }
        ASSERT_EQ(results[e], WireError::kNone) << "tick " << tick;
        ++accepted;
        ASSERT_TRUE(ReconstructPalette(codec, x.out, palette, mesh));
        for (int j = 0; j < n; ++j) {
          for (int c = 0; c < 4; ++c) {
            for (int r = 0; r < 3; ++r) {
              // == : the same value (a -0 where glm adds a 0 term and gets +0 is the same).
              ASSERT_EQ(x.mesh[j][c][r], mesh[j][c][r]) << "joint " << j << " tick " << tick;
            }
          }
          // The encoder's target: X_j = palette_j * bind_j as glm computes it.
          const double error =
              JointError(mesh[j], x.palette[j] * codec.binds[j], codec.lever_arms[j]);
          EXPECT_LE(error, codec.tolerance * (1.0 + 1e-5)) << "joint " << j << " tick " << tick;
          worst = std::max(worst, error / codec.tolerance);
        }
        x.previous = x.out;
        x.has_previous = true;
      }
    }
    std::printf("%s: %d of %zu poses quantised, worst joint error %.3f of its tolerance\n",
                rig.name.c_str(), accepted, 120 * entities.size(), worst);
    EXPECT_GT(accepted, 0);
  }
}

TEST(QuantizePoses, SameBitsOneAtATimeInBatchesAndOnEveryInstructionSet) {
  std::vector<QuantizeIsa> isas = {QuantizeIsa::kSse2};
  if (QuantizeIsaSupported(QuantizeIsa::kAvx2)) isas.push_back(QuantizeIsa::kAvx2);
  for (const RigCase& rig : Rigs()) {
    SCOPED_TRACE(rig.name);
    const RigCodec& codec = *rig.codec;
    // Reference: SSE2, one entity per call.
    std::vector<Entity> reference = MakeEntities(codec, 13);
    std::vector<std::vector<QuantizedPose>> expected;
    std::vector<std::vector<WireError>> expected_results;
    for (int tick = 0; tick < 30; ++tick) {
      const auto results = Quantize(rig, reference, tick, 1, QuantizeIsa::kSse2);
      expected.emplace_back();
      expected_results.push_back(results);
      for (size_t e = 0; e < reference.size(); ++e) {
        if (!rig.may_refuse) {
          ASSERT_EQ(results[e], WireError::kNone);
        }
        expected.back().push_back(reference[e].out);
        reference[e].previous = reference[e].out;
        reference[e].has_previous = results[e] == WireError::kNone;
      }
    }
    for (QuantizeIsa isa : isas) {
      for (size_t batch : {1u, 3u, 8u, 13u}) {
        SCOPED_TRACE("isa " + std::to_string(static_cast<int>(isa)) + " batch " +
                     std::to_string(batch));
        std::vector<Entity> entities = MakeEntities(codec, reference.size());
        for (int tick = 0; tick < 30; ++tick) {
          const auto results = Quantize(rig, entities, tick, batch, isa);
          for (size_t e = 0; e < entities.size(); ++e) {
            const QuantizedPose& want = expected[static_cast<size_t>(tick)][e];
            ASSERT_EQ(results[e], expected_results[static_cast<size_t>(tick)][e]);
            entities[e].has_previous = results[e] == WireError::kNone;
            entities[e].previous = entities[e].out;
            if (results[e] != WireError::kNone) continue;
            for (int j = 0; j < codec.num_joints(); ++j) {
              ASSERT_TRUE(entities[e].out.joints[j] == want.joints[j])
                  << "tick " << tick << " entity " << e << " joint " << j;
            }
          }
        }
      }
    }
  }
}

TEST(QuantizePoses, RefusesWhatCompactCannotCarryAndOnlyForThatEntity) {
  const testing::SyntheticRig rig = testing::MakeSyntheticRig();
  const RigCodec& codec = rig.codec;
  const int n = codec.num_joints();
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Each damages entity e's palette in one way (entity 0 stays good).
  const std::vector<std::pair<const char*, std::function<void(std::vector<glm::mat4>&)>>> damage = {
      {"good", [](std::vector<glm::mat4>&) {}},
      {"NaN", [](std::vector<glm::mat4>& p) { p[3][0][0] = kNaN; }},
      {"infinite translation", [](std::vector<glm::mat4>& p) { p[7][3][1] = kInf; }},
      {"shear",
       [&](std::vector<glm::mat4>& p) {
         glm::mat4 shear(1.0f);
         shear[1][0] = 0.5f;  // x += 0.5 y: not T*R*S
         p[5] = p[5] * codec.inverse_binds[5] * shear * codec.binds[5];
       }},
      {"degenerate scale",
       [&](std::vector<glm::mat4>& p) {
         glm::mat4 flat(1.0f);
         flat[2] = glm::vec4(0.0f);  // z collapses
         p[9] = p[9] * codec.inverse_binds[9] * flat * codec.binds[9];
       }},
      {"translation out of range",
       [&](std::vector<glm::mat4>& p) {
         // 2^31 translation steps away from its parent: past the integers' range.
         p[4][3][0] += 2147483648.0f * codec.translation_steps[4];
       }},
      {"root translation out of range",
       [&](std::vector<glm::mat4>& p) { p[0][3][2] = 4e9f * codec.translation_steps[0]; }},
  };
  std::vector<std::vector<glm::mat4>> palettes(damage.size()), meshes(damage.size());
  std::vector<QuantizedPose> outs(damage.size()), single(damage.size());
  std::vector<PoseJob> jobs(damage.size());
  for (size_t e = 0; e < damage.size(); ++e) {
    rig.Palette(0.37 + 0.01 * e, palettes[e]);
    damage[e].second(palettes[e]);
    meshes[e].resize(static_cast<size_t>(n));
    outs[e].Resize(codec);
    single[e].Resize(codec);
    jobs[e].in.palette = palettes[e];
    jobs[e].joint_mesh = meshes[e];
    jobs[e].out = &outs[e];
  }
  for (QuantizeIsa isa : {QuantizeIsa::kSse2, QuantizeIsa::kBest}) {
    QuantizePoses(codec, jobs, isa);
    for (size_t e = 0; e < damage.size(); ++e) {
      SCOPED_TRACE(damage[e].first);
      PoseInput in;
      in.palette = palettes[e];
      std::vector<glm::mat4> scratch(static_cast<size_t>(n));
      const WireError alone = QuantizePose(codec, in, nullptr, scratch, single[e]);
      EXPECT_EQ(jobs[e].result, alone);
      EXPECT_EQ(alone, e == 0 ? WireError::kNone : WireError::kNotRepresentable);
      if (e == 0) {
        for (int j = 0; j < n; ++j) EXPECT_TRUE(outs[e].joints[j] == single[e].joints[j]);
      }
    }
  }
  // A model matrix or morph weight that is not finite is refused too.
  PoseInput in;
  in.palette = palettes[0];
  in.model[3][0] = kNaN;
  std::vector<glm::mat4> scratch(static_cast<size_t>(n));
  EXPECT_EQ(QuantizePose(codec, in, nullptr, scratch, single[0]), WireError::kNotRepresentable);
  // And a pose of another rig's size is a mismatch, not a crash.
  in.model = glm::mat4(1.0f);
  in.palette = std::span<const glm::mat4>(palettes[0]).first(3);
  EXPECT_EQ(QuantizePose(codec, in, nullptr, scratch, single[0]), WireError::kRigMismatch);
}

}  // namespace
}  // namespace posecast::protocol
