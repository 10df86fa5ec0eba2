#include "anim/blending_job.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

using testing::AxisAngle;

constexpr float kPi = 3.14159265358979f;

Transform MakeTransform(const glm::vec3& t, const glm::quat& r, const glm::vec3& s) {
  Transform x;
  x.translation = t;
  x.rotation = r;
  x.scale = s;
  return x;
}

// Same rotation up to the sign of the quaternion.
void ExpectSameRotation(const glm::quat& a, const glm::quat& b, float tolerance) {
  EXPECT_NEAR(std::fabs(glm::dot(a, b)), 1.0f, tolerance)
      << "a=" << a.w << "," << a.x << "," << a.y << "," << a.z << " b=" << b.w << "," << b.x << ","
      << b.y << "," << b.z;
}

TEST(JobValidity, BlendingJob) {
  std::vector<Transform> a(3), b(3), rest(3), output(3);
  std::vector<float> mask(3, 1.0f);
  std::vector<float> morph_a(2), morph_out(2);
  std::array<BlendLayer, 2> layers;
  layers[0].pose = a;
  layers[0].weight = 0.5f;
  layers[1].pose = b;
  layers[1].weight = 0.5f;
  layers[1].joint_weights = mask;
  std::array<BlendLayer, 1> additive;
  additive[0].pose = a;
  additive[0].weight = 1.0f;

  const auto make_job = [&] {
    BlendingJob job;
    job.layers = layers;
    job.additive_layers = additive;
    job.rest_pose = rest;
    job.output = output;
    return job;
  };
  EXPECT_TRUE(make_job().Validate());
  EXPECT_TRUE(make_job().Run());

  const Transform sentinel = MakeTransform(glm::vec3(42.0f), glm::quat(1, 0, 0, 0), glm::vec3(7));
  const auto expect_invalid = [&](const BlendingJob& job) {
    std::fill(output.begin(), output.end(), sentinel);
    EXPECT_FALSE(job.Validate());
    EXPECT_FALSE(job.Run());
    for (const Transform& t : output) EXPECT_EQ(t.translation, sentinel.translation);
  };
  const auto with_layer = [&](auto change) {
    const std::array<BlendLayer, 2> saved = layers;
    change(layers);
    expect_invalid(make_job());
    layers = saved;
  };
  {
    BlendingJob job = make_job();
    job.rest_pose = std::span<const Transform>(rest).first(2);
    expect_invalid(job);
  }
  {
    BlendingJob job = make_job();
    job.output = std::span<Transform>(output).first(2);
    expect_invalid(job);
  }
  with_layer([&](auto& l) { l[0].pose = std::span<const Transform>(a).first(2); });
  with_layer([&](auto& l) { l[0].weight = -0.1f; });
  with_layer([&](auto& l) { l[0].weight = std::nanf(""); });
  with_layer([&](auto& l) { l[0].weight = INFINITY; });
  with_layer([&](auto& l) { l[1].joint_weights = std::span<const float>(mask).first(2); });
  {
    mask[1] = 1.5f;
    expect_invalid(make_job());
    mask[1] = std::nanf("");
    expect_invalid(make_job());
    mask[1] = -0.25f;
    expect_invalid(make_job());
    mask[1] = 1.0f;
  }
  {
    // A layer carrying morph weights needs a morph output of the same size.
    with_layer([&](auto& l) { l[0].morph_weights = morph_a; });
    BlendingJob job = make_job();
    job.morph_output = std::span<float>(morph_out).first(1);
    layers[0].morph_weights = morph_a;
    expect_invalid(job);
    layers[0].morph_weights = {};
  }
  {
    BlendingJob job = make_job();
    job.morph_output = morph_out;
    job.rest_morph_weights = std::span<const float>(morph_a).first(1);
    expect_invalid(job);
  }
  {
    additive[0].weight = 1.5f;  // additive weights are in [0, 1]
    expect_invalid(make_job());
    additive[0].weight = 1.0f;
    additive[0].pose = std::span<const Transform>(a).first(1);
    expect_invalid(make_job());
    additive[0].pose = a;
  }
  {
    std::vector<BlendLayer> many(kMaxBlendLayers + 1, layers[0]);
    BlendingJob job = make_job();
    job.layers = many;
    expect_invalid(job);
  }
  EXPECT_TRUE(make_job().Run());
}

// Blends one-slot poses with the given weights (in the given order).
Transform BlendOne(const std::vector<Transform>& poses, const std::vector<float>& weights) {
  std::vector<BlendLayer> layers(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    layers[i].pose = std::span<const Transform>(&poses[i], 1);
    layers[i].weight = weights[i];
  }
  const Transform rest;
  Transform out;
  BlendingJob job;
  job.layers = layers;
  job.rest_pose = std::span<const Transform>(&rest, 1);
  job.output = std::span<Transform>(&out, 1);
  EXPECT_TRUE(job.Run());
  return out;
}

TEST(TwoWay, EqualsGlmSlerp) {
  const Transform a = MakeTransform({1, 2, 3}, AxisAngle(0.4f, {1, 0, 0}), {1, 1, 1});
  const Transform b = MakeTransform({3, 2, 1}, AxisAngle(2.1f, {0, 1, 1}), {2, 3, 4});
  for (const float wb : {0.1f, 0.3f, 0.5f, 0.8f}) {
    const Transform out = BlendOne({a, b}, {1.0f - wb, wb});
    const float u = wb;  // weights sum to 1
    const glm::quat expected = glm::slerp(a.rotation, b.rotation, u);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(out.rotation[c], expected[c], 1e-6f);
    const glm::vec3 t = glm::mix(a.translation, b.translation, u);
    const glm::vec3 s = glm::mix(a.scale, b.scale, u);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(out.translation[c], t[c], 1e-6f);
      EXPECT_NEAR(out.scale[c], s[c], 1e-6f);
    }
  }
  // Unnormalised weights: only the ratio counts.
  const Transform scaled = BlendOne({a, b}, {3.0f, 1.0f});
  const glm::quat expected = glm::slerp(a.rotation, b.rotation, 0.25f);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(scaled.rotation[c], expected[c], 1e-6f);
}

TEST(TwoWay, ShortWayWhenOneInputIsNegated) {
  const Transform a = MakeTransform({}, glm::quat(1, 0, 0, 0), {1, 1, 1});
  const Transform b = MakeTransform({}, -AxisAngle(kPi / 2, {0, 0, 1}), {1, 1, 1});
  const Transform out = BlendOne({a, b}, {0.5f, 0.5f});
  ExpectSameRotation(out.rotation, AxisAngle(kPi / 4, {0, 0, 1}), 1e-6f);
}

// Normalised weighted quaternion sum in double precision, aligned to the max-weight input.
glm::dquat ReferenceNWay(const std::vector<Transform>& poses, const std::vector<float>& weights) {
  const size_t ref =
      static_cast<size_t>(std::max_element(weights.begin(), weights.end()) - weights.begin());
  const glm::dquat q_ref(poses[ref].rotation);
  glm::dquat sum(0, 0, 0, 0);
  for (size_t i = 0; i < poses.size(); ++i) {
    glm::dquat q(poses[i].rotation);
    if (glm::dot(q, q_ref) < 0.0) q = -q;
    sum = sum + q * static_cast<double>(weights[i]);
  }
  return glm::normalize(sum);
}

TEST(NWay, InvariantToInputOrder) {
  // Spread-out rotations, some given with the "wrong" sign, and distinct weights.
  const std::vector<Transform> poses = {
      MakeTransform({1, 0, 0}, AxisAngle(0.3f, {1, 0, 0}), {1, 1, 1}),
      MakeTransform({0, 1, 0}, -AxisAngle(1.9f, {0, 1, 0}), {2, 1, 1}),
      MakeTransform({0, 0, 1}, AxisAngle(2.8f, {1, 1, 0}), {1, 3, 1}),
      MakeTransform({1, 1, 1}, -AxisAngle(-1.2f, {0, 1, 1}), {1, 1, 0.5f}),
  };
  const std::vector<float> weights = {0.15f, 0.4f, 0.3f, 0.35f};
  std::vector<size_t> order(poses.size());
  std::iota(order.begin(), order.end(), 0);
  const Transform first = BlendOne(poses, weights);
  int permutations = 0;
  do {
    std::vector<Transform> p;
    std::vector<float> w;
    for (const size_t i : order) {
      p.push_back(poses[i]);
      w.push_back(weights[i]);
    }
    const Transform out = BlendOne(p, w);
    // Bit-identical: the rule sums in a canonical (weight) order.
    EXPECT_EQ(out.rotation, first.rotation);
    EXPECT_EQ(out.translation, first.translation);
    EXPECT_EQ(out.scale, first.scale);
    ++permutations;
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(permutations, 24);

  const glm::dquat expected = ReferenceNWay(poses, weights);
  EXPECT_NEAR(first.rotation.w, expected.w, 1e-6);
  EXPECT_NEAR(first.rotation.x, expected.x, 1e-6);
  EXPECT_NEAR(first.rotation.y, expected.y, 1e-6);
  EXPECT_NEAR(first.rotation.z, expected.z, 1e-6);
  const float total = 0.15f + 0.4f + 0.3f + 0.35f;
  EXPECT_NEAR(first.translation.x, (0.15f + 0.35f) / total, 1e-6f);
  EXPECT_NEAR(first.scale.z, (0.15f + 0.4f + 0.3f + 0.35f * 0.5f) / total, 1e-6f);
}

TEST(NWay, AlignsToTheHighestWeightInput) {
  // Three inputs: the sign of each quaternion must not matter.
  std::vector<Transform> poses = {
      MakeTransform({}, AxisAngle(0.2f, {0, 0, 1}), {1, 1, 1}),
      MakeTransform({}, AxisAngle(2.9f, {0, 0, 1}), {1, 1, 1}),
      MakeTransform({}, AxisAngle(-2.9f, {0, 0, 1}), {1, 1, 1}),
  };
  const std::vector<float> weights = {0.5f, 0.3f, 0.2f};
  const Transform reference = BlendOne(poses, weights);
  for (int flips = 1; flips < 8; ++flips) {
    std::vector<Transform> flipped = poses;
    for (int i = 0; i < 3; ++i) {
      if (flips & (1 << i)) flipped[i].rotation = -flipped[i].rotation;
    }
    ExpectSameRotation(BlendOne(flipped, weights).rotation, reference.rotation, 1e-6f);
  }
  ExpectSameRotation(reference.rotation, glm::quat(ReferenceNWay(poses, weights)), 1e-6f);
}

TEST(Weights, ZeroTotalGivesTheRestPose) {
  std::vector<Transform> pose(2, MakeTransform({5, 5, 5}, AxisAngle(1, {1, 0, 0}), {2, 2, 2}));
  std::vector<Transform> rest(2, MakeTransform({1, 2, 3}, AxisAngle(0.5f, {0, 1, 0}), {1, 1, 1}));
  std::vector<Transform> out(2);
  std::array<BlendLayer, 1> layers;
  layers[0].pose = pose;
  layers[0].weight = 0.0f;
  BlendingJob job;
  job.layers = layers;
  job.rest_pose = rest;
  job.output = out;
  ASSERT_TRUE(job.Run());
  EXPECT_EQ(out[0].translation, rest[0].translation);
  EXPECT_EQ(out[1].rotation, rest[1].rotation);
  // A single contributing layer is taken as is, whatever its weight.
  layers[0].weight = 0.01f;
  ASSERT_TRUE(job.Run());
  EXPECT_EQ(out[0].translation, pose[0].translation);
  EXPECT_EQ(out[1].rotation, pose[1].rotation);
}

TEST(Masks, ConfineALayerToItsSlots) {
  const Transform a = MakeTransform({0, 0, 0}, glm::quat(1, 0, 0, 0), {1, 1, 1});
  const Transform b = MakeTransform({2, 0, 0}, AxisAngle(1.0f, {0, 1, 0}), {1, 1, 1});
  std::vector<Transform> pose_a(3, a), pose_b(3, b), rest(3), out(3);
  std::vector<float> mask = {0.0f, 1.0f, 0.5f};  // layer b only on slots 1 and 2
  std::array<BlendLayer, 2> layers;
  layers[0].pose = pose_a;
  layers[0].weight = 1.0f;
  layers[1].pose = pose_b;
  layers[1].weight = 1.0f;
  layers[1].joint_weights = mask;
  BlendingJob job;
  job.layers = layers;
  job.rest_pose = rest;
  job.output = out;
  ASSERT_TRUE(job.Run());
  EXPECT_EQ(out[0].translation, a.translation);
  EXPECT_EQ(out[0].rotation, a.rotation);
  EXPECT_NEAR(out[1].translation.x, 1.0f, 1e-6f);
  ExpectSameRotation(out[1].rotation, AxisAngle(0.5f, {0, 1, 0}), 1e-6f);
  EXPECT_NEAR(out[2].translation.x, 2.0f / 3.0f, 1e-6f);  // weights 1 and 0.5
  ExpectSameRotation(out[2].rotation, AxisAngle(1.0f / 3.0f, {0, 1, 0}), 1e-6f);
}

TEST(Additive, DeltaReappliedGivesThePose) {
  const std::vector<Transform> reference = {
      MakeTransform({1, 0, 0}, AxisAngle(0.3f, {0, 0, 1}), {1, 2, 1}),
      MakeTransform({0, 1, 0}, AxisAngle(-0.8f, {1, 1, 0}), {1, 1, 0})};
  const std::vector<Transform> pose = {
      MakeTransform({1, 3, 0}, AxisAngle(1.3f, {0, 0, 1}), {2, 2, 1}),
      MakeTransform({0, 1, 5}, AxisAngle(0.4f, {1, 0, 1}), {1, 1, 3})};
  std::vector<Transform> delta(2);
  ComputeAdditiveDelta(pose, reference, delta);
  EXPECT_EQ(delta[1].scale.z, 1.0f);  // reference scale 0 gives 1

  std::vector<Transform> rest(2), out(2);
  std::array<BlendLayer, 1> base;
  base[0].pose = reference;
  base[0].weight = 1.0f;
  std::array<BlendLayer, 1> additive;
  additive[0].pose = delta;
  additive[0].weight = 1.0f;
  BlendingJob job;
  job.layers = base;
  job.additive_layers = additive;
  job.rest_pose = rest;
  job.output = out;
  ASSERT_TRUE(job.Run());
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(out[0].translation[c], pose[0].translation[c], 1e-6f);
  ExpectSameRotation(out[0].rotation, pose[0].rotation, 1e-6f);
  ExpectSameRotation(out[1].rotation, pose[1].rotation, 1e-6f);
  EXPECT_NEAR(out[0].scale.x, 2.0f, 1e-6f);

  // Half weight: half the translation, half the rotation angle (about the delta's axis).
  additive[0].weight = 0.5f;
  ASSERT_TRUE(job.Run());
  EXPECT_NEAR(out[0].translation.y, 1.5f, 1e-6f);
  ExpectSameRotation(out[0].rotation, AxisAngle(0.8f, {0, 0, 1}), 1e-6f);
  EXPECT_NEAR(out[0].scale.x, 1.5f, 1e-6f);
}

// Rotation angle between two unit quaternions, sign-insensitive: with φ the quaternion angle
// between them, |a - b| = 2 sin(φ / 2) and the rotation angle is 2φ (accurate at small angles).
double RotationAngle(const glm::quat& a, const glm::quat& b) {
  const glm::dquat da = glm::normalize(glm::dquat(a));
  glm::dquat db = glm::normalize(glm::dquat(b));
  if (glm::dot(da, db) < 0.0) db = -db;
  const glm::dvec4 diff(da.x - db.x, da.y - db.y, da.z - db.z, da.w - db.w);
  return 4.0 * std::asin(std::min(1.0, glm::length(diff) / 2.0));
}

// The job's fast arithmetic (the unmasked 2-way rule in one InterpolatePoses, additive layers
// with the fast slerp) against `reference` (exact slerp slot by slot) over the whole input range:
// near-identical, near-opposite (the short way flips at a quaternion angle of π/2) and everything
// between, weights across (0, 1). The bound for any slerp approximation is 1e-5 rad.
TEST(FastPath, TwoWayAndAdditiveWithinTheSlerpBoundOfTheReference) {
  constexpr size_t kSlots = 64;
  std::vector<Transform> a(kSlots), b(kSlots), rest(kSlots), fast(kSlots), exact(kSlots);
  std::vector<double> angles;
  for (int e = 1; e <= 7; ++e) {
    const double small = std::pow(10.0, -e);
    angles.insert(angles.end(), {small, kPi / 2 - small, kPi / 2 + small, kPi - small});
  }
  for (int i = 0; i <= 36; ++i) angles.push_back(kPi * i / 36.0);
  double worst = 0.0;
  for (size_t start = 0; start < angles.size(); start += kSlots) {
    for (size_t s = 0; s < kSlots; ++s) {
      // Quaternion angle θ between a and b: b = a · (rotation by 2θ about some axis).
      const double theta = angles[(start + s) % angles.size()];
      const glm::vec3 axis =
          glm::normalize(glm::vec3(std::sin(1.0f + s), std::cos(2.0f * s), 0.5f));
      a[s] = MakeTransform({0.1f * s, 1, 2}, AxisAngle(0.37f * s, {0, 1, 1}), {1, 1, 1});
      b[s] = MakeTransform({1, 0.2f * s, 3}, a[s].rotation * AxisAngle(2.0f * float(theta), axis),
                           {2, 1, 0.5f});
    }
    for (const float u : {0.001f, 0.1f, 0.25f, 0.5f, 0.7f, 0.9f, 0.999f}) {
      const std::array<BlendLayer, 2> layers = {BlendLayer{a, 1.0f - u, {}, {}},
                                                BlendLayer{b, u, {}, {}}};
      const std::array<BlendLayer, 1> base = {BlendLayer{a, 1.0f, {}, {}}};
      const std::array<BlendLayer, 1> additive = {BlendLayer{b, u, {}, {}}};
      for (int additive_rule = 0; additive_rule < 2; ++additive_rule) {
        for (int reference = 0; reference < 2; ++reference) {
          BlendingJob job;
          job.layers = additive_rule != 0 ? std::span<const BlendLayer>(base)
                                          : std::span<const BlendLayer>(layers);
          if (additive_rule != 0) job.additive_layers = additive;
          job.rest_pose = rest;
          job.output = reference != 0 ? exact : fast;
          job.reference = reference != 0;
          ASSERT_TRUE(job.Run());
        }
        for (size_t s = 0; s < kSlots; ++s) {
          worst = std::max(worst, RotationAngle(fast[s].rotation, exact[s].rotation));
          for (int c = 0; c < 3; ++c) {
            EXPECT_NEAR(fast[s].translation[c], exact[s].translation[c], 1e-5f);
            EXPECT_NEAR(fast[s].scale[c], exact[s].scale[c], 1e-6f);
          }
        }
      }
    }
  }
  std::printf("BlendingJob fast vs reference: worst rotation %.3g rad\n", worst);
  EXPECT_LE(worst, 1e-5);
}

TEST(Morphs, BlendedLinearlyByLayerWeight) {
  std::vector<Transform> pose(1), rest(1), out(1);
  const std::vector<float> m0 = {1.0f, 0.0f}, m1 = {0.0f, 1.0f}, delta = {0.1f, 0.2f};
  std::vector<float> morph_out(2);
  std::array<BlendLayer, 2> layers;
  layers[0].pose = pose;
  layers[0].weight = 0.75f;
  layers[0].morph_weights = m0;
  layers[1].pose = pose;
  layers[1].weight = 0.25f;
  layers[1].morph_weights = m1;
  std::array<BlendLayer, 1> additive;
  additive[0].pose = pose;
  additive[0].weight = 0.5f;
  additive[0].morph_weights = delta;
  BlendingJob job;
  job.layers = layers;
  job.rest_pose = rest;
  job.output = out;
  job.morph_output = morph_out;
  ASSERT_TRUE(job.Run());
  EXPECT_FLOAT_EQ(morph_out[0], 0.75f);
  EXPECT_FLOAT_EQ(morph_out[1], 0.25f);
  job.additive_layers = additive;
  ASSERT_TRUE(job.Run());
  EXPECT_FLOAT_EQ(morph_out[0], 0.8f);
  EXPECT_FLOAT_EQ(morph_out[1], 0.35f);
  // No weight at all: the rest morph weights.
  const std::vector<float> rest_morphs = {0.5f, 0.125f};
  layers[0].weight = layers[1].weight = 0.0f;
  job.additive_layers = {};
  job.rest_morph_weights = rest_morphs;
  ASSERT_TRUE(job.Run());
  EXPECT_FLOAT_EQ(morph_out[0], 0.5f);
  EXPECT_FLOAT_EQ(morph_out[1], 0.125f);
}

}  // namespace
}  // namespace posecast::anim
