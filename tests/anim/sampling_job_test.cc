#include "anim/sampling_job.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "anim/slerp.h"
#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

using testing::AddTrack;
using testing::AppendQuat;
using testing::AxisAngle;
using testing::MakeChain;

constexpr float kPi = 3.14159265358979f;

// Double-precision slerp the short way, written from the definition.
std::array<double, 4> ReferenceSlerp(const glm::quat& a, const glm::quat& b, double u) {
  const double qa[4] = {a.x, a.y, a.z, a.w};
  double qb[4] = {b.x, b.y, b.z, b.w};
  double d = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3];
  if (d < 0.0) {
    d = -d;
    for (double& c : qb) c = -c;
  }
  std::array<double, 4> r;
  if (d > 1.0 - 1e-12) {
    double length2 = 0.0;
    for (int c = 0; c < 4; ++c) {
      r[c] = (1.0 - u) * qa[c] + u * qb[c];
      length2 += r[c] * r[c];
    }
    for (double& c : r) c /= std::sqrt(length2);
    return r;
  }
  const double theta = std::acos(d);
  const double wa = std::sin((1.0 - u) * theta) / std::sin(theta);
  const double wb = std::sin(u * theta) / std::sin(theta);
  for (int c = 0; c < 4; ++c) r[c] = wa * qa[c] + wb * qb[c];
  return r;
}

TEST(JobValidity, SamplingJob) {
  const Skeleton skeleton = MakeChain(3);
  Clip clip;
  AddTrack(clip, 1, TrackPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f},
           {0, 0, 0, 1, 1, 1});
  ASSERT_EQ(clip.Validate(skeleton), "");
  SamplingContext context;
  context.Resize(clip.num_tracks());
  std::vector<Transform> output(3);
  std::vector<float> morphs(1);

  const auto make_job = [&] {
    SamplingJob job;
    job.skeleton = &skeleton;
    job.clip = &clip;
    job.context = &context;
    job.time = 0.5f;
    job.output = output;
    return job;
  };
  EXPECT_TRUE(make_job().Validate());
  EXPECT_TRUE(make_job().Run());

  const Transform sentinel{glm::vec3(42.0f), glm::quat(1, 0, 0, 0), glm::vec3(42.0f)};
  const auto expect_invalid = [&](const SamplingJob& job) {
    std::fill(output.begin(), output.end(), sentinel);
    EXPECT_FALSE(job.Validate());
    EXPECT_FALSE(job.Run());
    for (const Transform& t : output) EXPECT_EQ(t.translation, sentinel.translation);
  };
  {
    SamplingJob job = make_job();
    job.skeleton = nullptr;
    expect_invalid(job);
  }
  {
    SamplingJob job = make_job();
    job.clip = nullptr;
    expect_invalid(job);
  }
  {
    SamplingJob job = make_job();
    job.context = nullptr;
    expect_invalid(job);
  }
  {
    SamplingContext wrong;
    wrong.Resize(clip.num_tracks() + 1);
    SamplingJob job = make_job();
    job.context = &wrong;
    expect_invalid(job);
  }
  {
    SamplingJob job = make_job();
    job.output = std::span<Transform>(output).first(2);
    expect_invalid(job);
  }
  {
    // The chain has no morph targets: a morph output must then be empty.
    SamplingJob job = make_job();
    job.morph_weights = morphs;
    expect_invalid(job);
  }
  {
    SamplingJob job = make_job();
    job.time = std::nanf("");
    expect_invalid(job);
  }
  {
    SamplingJob job = make_job();
    job.time = INFINITY;
    expect_invalid(job);
  }
}

// One translation track, x only varies, sampled through SampleTrack.
float SampleX(const Clip& clip, float t) {
  uint32_t cursor = 0;
  float out[3];
  SampleTrack(clip, clip.tracks[0], t, cursor, out);
  return out[0];
}

TEST(Step, ExactlyAtAKeyGivesThatKey) {
  Clip clip;
  AddTrack(clip, 0, TrackPath::kTranslation, Interpolation::kStep, {0.0f, 1.0f, 2.0f},
           {0, 0, 0, 10, 0, 0, 20, 0, 0});
  EXPECT_EQ(SampleX(clip, 0.0f), 0.0f);
  EXPECT_EQ(SampleX(clip, std::nextafter(1.0f, 0.0f)), 0.0f);
  EXPECT_EQ(SampleX(clip, 1.0f), 10.0f);
  EXPECT_EQ(SampleX(clip, 1.5f), 10.0f);
  EXPECT_EQ(SampleX(clip, 2.0f), 20.0f);
  EXPECT_EQ(SampleX(clip, -3.0f), 0.0f);
  EXPECT_EQ(SampleX(clip, 7.0f), 20.0f);
}

TEST(Linear, InterpolatesAndHoldsOutsideTheKeys) {
  Clip clip;
  AddTrack(clip, 0, TrackPath::kTranslation, Interpolation::kLinear, {1.0f, 3.0f},
           {2, 4, 6, 6, 8, 10});
  uint32_t cursor = 0;
  float out[3];
  SampleTrack(clip, clip.tracks[0], 1.5f, cursor, out);
  EXPECT_FLOAT_EQ(out[0], 3.0f);
  EXPECT_FLOAT_EQ(out[1], 5.0f);
  EXPECT_FLOAT_EQ(out[2], 7.0f);
  SampleTrack(clip, clip.tracks[0], 3.0f, cursor, out);  // exactly the last key
  EXPECT_EQ(out[0], 6.0f);
  SampleTrack(clip, clip.tracks[0], 0.0f, cursor, out);
  EXPECT_EQ(out[0], 2.0f);
  SampleTrack(clip, clip.tracks[0], 100.0f, cursor, out);
  EXPECT_EQ(out[2], 10.0f);
}

TEST(Linear, SingleKeyTrackHoldsItsKey) {
  Clip clip;
  AddTrack(clip, 0, TrackPath::kScale, Interpolation::kLinear, {0.5f}, {2, 3, 4});
  for (const float t : {-1.0f, 0.5f, 0.75f, 9.0f}) {
    uint32_t cursor = 0;
    float out[3];
    SampleTrack(clip, clip.tracks[0], t, cursor, out);
    EXPECT_EQ(out[0], 2.0f);
    EXPECT_EQ(out[1], 3.0f);
    EXPECT_EQ(out[2], 4.0f);
  }
}

// Rotation track from identity to `end` over [0, 1], sampled at u.
glm::quat SampleRotation(const glm::quat& start, const glm::quat& end, float u) {
  Clip clip;
  std::vector<float> values;
  AppendQuat(values, start);
  AppendQuat(values, end);
  AddTrack(clip, 0, TrackPath::kRotation, Interpolation::kLinear, {0.0f, 1.0f}, values);
  uint32_t cursor = 0;
  float out[4];
  SampleTrack(clip, clip.tracks[0], u, cursor, out);
  return glm::quat(out[3], out[0], out[1], out[2]);
}

TEST(Linear, RotationTakesTheShortWay) {
  const glm::quat identity(1, 0, 0, 0);
  const glm::quat quarter = AxisAngle(kPi / 2, {0, 0, 1});
  const glm::quat expected = AxisAngle(kPi / 4, {0, 0, 1});
  // q and -q are the same rotation: both must give the 45-degree halfway rotation, on the
  // first key's hemisphere, not the 135-degree way round through -q.
  for (const glm::quat& end : {quarter, -quarter}) {
    const glm::quat half = SampleRotation(identity, end, 0.5f);
    EXPECT_NEAR(half.w, expected.w, 1e-6f);
    EXPECT_NEAR(half.z, expected.z, 1e-6f);
    EXPECT_NEAR(half.x, 0.0f, 1e-6f);
    EXPECT_NEAR(half.y, 0.0f, 1e-6f);
  }
  // Naive component lerp toward -q would pass near the zero quaternion; slerp stays unit.
  const glm::quat near_end = SampleRotation(identity, -quarter, 0.9f);
  EXPECT_NEAR(glm::length(near_end), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::angle(near_end), 0.9f * kPi / 2, 1e-5f);
}

TEST(Linear, SlerpMatchesADoublePrecisionReference) {
  std::mt19937 rng(7);
  std::normal_distribution<float> normal;
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  double max_error = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const glm::quat a =
        glm::normalize(glm::quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    glm::quat b = glm::normalize(glm::quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    if (i % 4 == 0) {  // nearly equal pairs exercise the small-angle path
      const float scale = std::pow(10.0f, -1.0f - 6.0f * uniform(rng));
      b = glm::normalize(a + scale * glm::quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    }
    const float u = uniform(rng);
    const glm::quat r = SlerpShortWay(a, b, u);
    const std::array<double, 4> ref = ReferenceSlerp(a, b, u);
    for (int c = 0; c < 4; ++c) max_error = std::max(max_error, std::fabs(r[c] - ref[c]));
  }
  EXPECT_LT(max_error, 1e-6);
}

TEST(Linear, SlerpEndpointsAreTheKeys) {
  const glm::quat a = AxisAngle(0.3f, {1, 2, 3});
  const glm::quat b = AxisAngle(2.0f, {-1, 0, 1});
  const glm::quat at0 = SlerpShortWay(a, b, 0.0f);
  const glm::quat at1 = SlerpShortWay(a, b, 1.0f);
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(at0[c], a[c], 2e-7f);
    EXPECT_NEAR(at1[c], b[c], 2e-7f);
  }
}

TEST(CubicSpline, MatchesAHandComputation) {
  // Keys at t = 1 and 3 (interval 2); per key: in-tangent, value, out-tangent. The first key's
  // in-tangent and the last key's out-tangent are never used (set to 99 to show it).
  Clip clip;
  AddTrack(clip, 0, TrackPath::kTranslation, Interpolation::kCubicSpline, {1.0f, 3.0f},
           {99, 99, 99, 0, 0, 0, 1, 2, 3,  //
            4, 5, 6, 10, 20, 30, 99, 99, 99});
  uint32_t cursor = 0;
  float out[3];
  // s = 0.5: basis 0.5 v0 + td*0.125 b0 + 0.5 v1 - td*0.125 a1 with td = 2:
  // x = 0.25*1 + 0.5*10 - 0.25*4 = 4.25, y = 0.5 + 10 - 1.25 = 9.25, z = 0.75 + 15 - 1.5 = 14.25.
  SampleTrack(clip, clip.tracks[0], 2.0f, cursor, out);
  EXPECT_FLOAT_EQ(out[0], 4.25f);
  EXPECT_FLOAT_EQ(out[1], 9.25f);
  EXPECT_FLOAT_EQ(out[2], 14.25f);
  // s = 0.25 (t = 1.5): h_v0 = 27/32, h_b0 = 2*9/64, h_v1 = 5/32, h_a1 = -2*3/64.
  SampleTrack(clip, clip.tracks[0], 1.5f, cursor, out);
  EXPECT_FLOAT_EQ(out[0], 9.0f / 32.0f * 1 + 5.0f / 32.0f * 10 - 6.0f / 64.0f * 4);
  // Outside the keys the values (not tangents) hold.
  SampleTrack(clip, clip.tracks[0], 0.0f, cursor, out);
  EXPECT_EQ(out[0], 0.0f);
  SampleTrack(clip, clip.tracks[0], 5.0f, cursor, out);
  EXPECT_EQ(out[0], 10.0f);
  EXPECT_EQ(out[2], 30.0f);
}

TEST(CubicSpline, RotationsAreNormalisedAfter) {
  Clip clip;
  std::vector<float> values;
  const glm::quat zero(0, 0, 0, 0);
  AppendQuat(values, zero);
  AppendQuat(values, glm::quat(1, 0, 0, 0));
  AppendQuat(values, glm::quat(0.5f, 0.5f, 0.0f, 0.0f));  // out-tangent, not unit
  AppendQuat(values, glm::quat(0.0f, 0.5f, 0.5f, 0.0f));
  AppendQuat(values, AxisAngle(1.0f, {0, 1, 0}));
  AppendQuat(values, zero);
  AddTrack(clip, 0, TrackPath::kRotation, Interpolation::kCubicSpline, {0.0f, 1.0f}, values);
  for (const float t : {0.1f, 0.4f, 0.5f, 0.77f}) {
    uint32_t cursor = 0;
    float q[4];
    SampleTrack(clip, clip.tracks[0], t, cursor, q);
    EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0f, 1e-6f);
  }
}

TEST(Cursor, AnyHintGivesTheSameSampleAsAFreshSearch) {
  Clip clip;
  std::vector<float> times;
  std::vector<float> values;
  for (int k = 0; k < 200; ++k) {
    times.push_back(0.01f * static_cast<float>(k) + 0.001f * static_cast<float>(k % 7));
    values.insert(values.end(), {static_cast<float>(k * k % 13), static_cast<float>(k), 0.0f});
  }
  AddTrack(clip, 0, TrackPath::kTranslation, Interpolation::kLinear, times, values);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> anywhere(-0.5f, 2.5f);
  uint32_t moving = 0;
  float t = -0.1f;
  for (int i = 0; i < 3000; ++i) {
    // Mostly small forward steps (the per-tick case), sometimes jumps anywhere (seek, reuse).
    t = i % 50 == 49 ? anywhere(rng) : t + 0.0041f;
    float with_hint[3];
    float fresh[3];
    uint32_t fresh_cursor = static_cast<uint32_t>(rng() % 400);  // possibly out of range
    SampleTrack(clip, clip.tracks[0], t, moving, with_hint);
    SampleTrack(clip, clip.tracks[0], t, fresh_cursor, fresh);
    ASSERT_EQ(with_hint[0], fresh[0]) << "t=" << t;
    ASSERT_EQ(with_hint[1], fresh[1]) << "t=" << t;
    ASSERT_EQ(moving, fresh_cursor);
    ASSERT_LE(moving, 199u);
  }
}

TEST(WrapTime, LoopPingPongAndClamp) {
  Clip clip;
  clip.start_time = 0.5f;
  clip.end_time = 2.5f;  // duration 2
  EXPECT_FLOAT_EQ(WrapTime(1.0f, clip, WrapMode::kLoop), 1.0f);
  EXPECT_FLOAT_EQ(WrapTime(3.0f, clip, WrapMode::kLoop), 1.0f);
  EXPECT_FLOAT_EQ(WrapTime(2.5f, clip, WrapMode::kLoop), 0.5f);
  EXPECT_FLOAT_EQ(WrapTime(-0.5f, clip, WrapMode::kLoop), 1.5f);
  EXPECT_FLOAT_EQ(WrapTime(10.75f, clip, WrapMode::kLoop), 0.75f);

  EXPECT_FLOAT_EQ(WrapTime(1.0f, clip, WrapMode::kPingPong), 1.0f);
  EXPECT_FLOAT_EQ(WrapTime(3.0f, clip, WrapMode::kPingPong), 2.0f);  // 0.5 s back from the end
  EXPECT_FLOAT_EQ(WrapTime(4.5f, clip, WrapMode::kPingPong), 0.5f);  // one full period
  EXPECT_FLOAT_EQ(WrapTime(5.0f, clip, WrapMode::kPingPong), 1.0f);
  EXPECT_FLOAT_EQ(WrapTime(0.0f, clip, WrapMode::kPingPong), 1.0f);  // backwards before start

  EXPECT_FLOAT_EQ(WrapTime(-4.0f, clip, WrapMode::kClamp), 0.5f);
  EXPECT_FLOAT_EQ(WrapTime(1.25f, clip, WrapMode::kClamp), 1.25f);
  EXPECT_FLOAT_EQ(WrapTime(9.0f, clip, WrapMode::kClamp), 2.5f);

  for (const WrapMode mode : {WrapMode::kClamp, WrapMode::kLoop, WrapMode::kPingPong}) {
    EXPECT_EQ(WrapTime(std::nanf(""), clip, mode), 0.5f);
    for (float t = -7.0f; t < 7.0f; t += 0.37f) {
      const float w = WrapTime(t, clip, mode);
      EXPECT_GE(w, clip.start_time);
      EXPECT_LE(w, clip.end_time);
    }
  }
  Clip instant;
  instant.start_time = instant.end_time = 1.0f;
  EXPECT_EQ(WrapTime(5.0f, instant, WrapMode::kLoop), 1.0f);
}

TEST(SamplingJob, AnimatedFieldsFromTheClipRestPoseElsewhere) {
  Skeleton skeleton = MakeChain(3);
  skeleton.rest_pose[1].rotation = AxisAngle(0.5f, {0, 1, 0});
  skeleton.rest_pose[2].scale = glm::vec3(2.0f);
  skeleton.mesh_slot = 0;
  skeleton.rest_morph_weights = {0.25f, 0.5f};
  Clip clip;
  AddTrack(clip, 1, TrackPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f},
           {0, 0, 0, 4, 0, 0});
  AddTrack(clip, 0, TrackPath::kWeights, Interpolation::kLinear, {0.0f, 1.0f}, {0, 0, 1, 1});
  ASSERT_EQ(clip.Validate(skeleton), "");
  SamplingContext context;
  context.Resize(clip.num_tracks());
  std::vector<Transform> output(3);
  std::vector<float> morphs(2, -1.0f);
  SamplingJob job;
  job.skeleton = &skeleton;
  job.clip = &clip;
  job.context = &context;
  job.time = 0.25f;
  job.output = output;
  job.morph_weights = morphs;
  ASSERT_TRUE(job.Run());
  EXPECT_FLOAT_EQ(output[1].translation.x, 1.0f);
  EXPECT_EQ(output[1].rotation, skeleton.rest_pose[1].rotation);
  EXPECT_EQ(output[2].scale, glm::vec3(2.0f));
  EXPECT_EQ(output[2].translation, skeleton.rest_pose[2].translation);
  EXPECT_FLOAT_EQ(morphs[0], 0.25f);
  EXPECT_FLOAT_EQ(morphs[1], 0.25f);

  // Without a weights track the rest morph weights come through.
  Clip no_weights = clip;
  no_weights.tracks.pop_back();
  context.Resize(no_weights.num_tracks());
  job.clip = &no_weights;
  ASSERT_TRUE(job.Run());
  EXPECT_EQ(morphs[0], 0.25f);
  EXPECT_EQ(morphs[1], 0.5f);
}

TEST(ShareKeyTimes, SamplesAreBitIdentical) {
  const Skeleton rig = testing::MakeBranchingRig(12);
  Clip clip = testing::MakeWaveClip(rig, 25, 1.5f, 0.4f);
  // Mix in tracks with their own times, STEP and CUBICSPLINE, between the shared ones.
  AddTrack(clip, 3, TrackPath::kScale, Interpolation::kStep, {0.1f, 0.7f}, {1, 1, 1, 2, 2, 2});
  AddTrack(clip, 4, TrackPath::kScale, Interpolation::kCubicSpline, {0.0f, 0.9f},
           {0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 1, 2, 2, 2, 0, 0, 0});
  AddTrack(clip, 5, TrackPath::kScale, Interpolation::kLinear, {0.2f, 0.3f, 1.1f},
           {1, 1, 1, 3, 3, 3, 1, 2, 1});
  std::swap(clip.tracks[1], clip.tracks[clip.tracks.size() - 2]);
  ASSERT_EQ(clip.Validate(rig), "");
  Clip shared = clip;
  ShareKeyTimes(shared);
  ASSERT_EQ(shared.Validate(rig), "");
  EXPECT_EQ(shared.num_tracks(), clip.num_tracks());
  EXPECT_LT(shared.times.size(), clip.times.size() / 10);

  SamplingContext context, shared_context;
  context.Resize(clip.num_tracks());
  shared_context.Resize(shared.num_tracks());
  std::vector<Transform> expected(12), actual(12);
  for (float t = -0.1f; t < 1.7f; t += 0.0123f) {
    SamplingJob job;
    job.skeleton = &rig;
    job.clip = &clip;
    job.context = &context;
    job.time = t;
    job.output = expected;
    ASSERT_TRUE(job.Run());
    job.clip = &shared;
    job.context = &shared_context;
    job.output = actual;
    ASSERT_TRUE(job.Run());
    for (size_t i = 0; i < 12; ++i) {
      ASSERT_EQ(actual[i].translation, expected[i].translation) << "t=" << t << " slot " << i;
      ASSERT_EQ(actual[i].rotation, expected[i].rotation) << "t=" << t << " slot " << i;
      ASSERT_EQ(actual[i].scale, expected[i].scale) << "t=" << t << " slot " << i;
    }
  }
}

TEST(SamplingJob, BatchedRotationsEqualSampleTrack) {
  // The job slerps LINEAR rotations in batches; SampleTrack does them one by one.
  const Skeleton rig = testing::MakeBranchingRig(40);  // more than one batch of rotations
  const Clip clip = testing::MakeWaveClip(rig, 9, 2.0f, 1.0f);
  SamplingContext context;
  context.Resize(clip.num_tracks());
  std::vector<Transform> pose(40);
  for (float t = 0.0f; t <= 2.0f; t += 0.037f) {
    SamplingJob job;
    job.skeleton = &rig;
    job.clip = &clip;
    job.context = &context;
    job.time = t;
    job.output = pose;
    ASSERT_TRUE(job.Run());
    for (const Track& track : clip.tracks) {
      if (track.path != TrackPath::kRotation) continue;
      uint32_t cursor = 0;
      float q[4];
      SampleTrack(clip, track, t, cursor, q);
      const glm::quat& r = pose[static_cast<size_t>(track.slot)].rotation;
      ASSERT_EQ(r.x, q[0]);
      ASSERT_EQ(r.y, q[1]);
      ASSERT_EQ(r.z, q[2]);
      ASSERT_EQ(r.w, q[3]);
    }
  }
}

}  // namespace
}  // namespace posecast::anim
