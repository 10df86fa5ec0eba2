// Key poses (PrepareClip): the load-time layout the SamplingJob interpolates whole, against
// the reference arithmetic (SampleTrack per track, exact slerp), cursor hints, and Validate
// refusing key poses that no longer match their tracks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "anim/clip.h"
#include "anim/sampling_job.h"
#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

using testing::AddTrack;

// A clip of LINEAR tracks sharing one range of times, with tracks the key poses leave out:
// other key times, STEP, CUBICSPLINE, a slot with only a scale track.
Clip MixedClip(const Skeleton& rig) {
  Clip clip = testing::MakeWaveClip(rig, 25, 1.5f, 0.4f);
  AddTrack(clip, 3, TrackPath::kScale, Interpolation::kStep, {0.1f, 0.7f}, {1, 1, 1, 2, 2, 2});
  AddTrack(clip, 4, TrackPath::kScale, Interpolation::kCubicSpline, {0.0f, 0.9f},
           {0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 1, 2, 2, 2, 0, 0, 0});
  AddTrack(clip, 5, TrackPath::kScale, Interpolation::kLinear, {0.2f, 0.3f, 1.1f},
           {1, 1, 1, 3, 3, 3, 1, 2, 1});
  return clip;
}

// Angle of the rotation between two quaternions, in double from the wedge product (accurate
// near zero, where acos of a float dot product is not).
double RotationAngle(const glm::quat& a, const glm::quat& b) {
  const double qa[4] = {a.x, a.y, a.z, a.w}, qb[4] = {b.x, b.y, b.z, b.w};
  double dot = 0.0, wedge = 0.0;
  for (int i = 0; i < 4; ++i) {
    dot += qa[i] * qb[i];
    for (int j = i + 1; j < 4; ++j) {
      const double m = qa[i] * qb[j] - qa[j] * qb[i];
      wedge += m * m;
    }
  }
  return 2.0 * std::atan2(std::sqrt(wedge), std::fabs(dot));
}

// Sampling a prepared clip (key poses, InterpolatePoses, fast slerp) agrees with the reference
// arithmetic (SampleTrack per track, exact slerp) within the fast slerp's bound; tracks outside
// the key poses and slots without tracks are the reference's bits.
TEST(KeyPoses, SampleLikeTheReferenceArithmetic) {
  const Skeleton rig = testing::MakeBranchingRig(14);
  const Clip plain = MixedClip(rig);
  Clip prepared = plain;
  PrepareClip(prepared, rig);
  ASSERT_EQ(prepared.Validate(rig), "");
  const KeyPoses& keys = prepared.key_poses;
  EXPECT_EQ(keys.num_keys, 25u);
  EXPECT_EQ(keys.num_slots, 14);
  EXPECT_EQ(keys.other_tracks.size(), 3u);
  EXPECT_EQ(keys.poses.size(), 25u * 14u);

  SamplingContext fast_context, reference_context;
  fast_context.Resize(prepared.num_tracks());
  reference_context.Resize(prepared.num_tracks());
  std::vector<Transform> fast(14), reference(14);
  double worst = 0.0;
  for (float t = -0.2f; t < 1.8f; t += 0.0071f) {
    SamplingJob job;
    job.skeleton = &rig;
    job.clip = &prepared;
    job.context = &fast_context;
    job.time = t;
    job.output = fast;
    ASSERT_TRUE(job.Run());
    job.context = &reference_context;
    job.output = reference;
    job.reference = true;
    ASSERT_TRUE(job.Run());
    for (size_t i = 0; i < 14; ++i) {
      worst = std::max(worst, RotationAngle(fast[i].rotation, reference[i].rotation));
      for (int c = 0; c < 3; ++c) {
        ASSERT_NEAR(fast[i].translation[c], reference[i].translation[c], 1e-6f) << t << " " << i;
      }
      if (i >= 3 && i <= 5) {  // scale from the tracks outside the key poses
        ASSERT_EQ(fast[i].scale, reference[i].scale) << t << " " << i;
      } else {
        ASSERT_EQ(fast[i].scale, rig.rest_pose[i].scale) << t << " " << i;
      }
    }
    if (t <= 0.0f || t >= 1.5f) {  // outside the keys the first / last key pose holds exactly
      for (size_t i = 0; i < 14; ++i) ASSERT_EQ(fast[i].rotation, reference[i].rotation);
    }
  }
  EXPECT_LE(worst, 2e-6);
  // The unprepared clip samples by the reference arithmetic.
  SamplingContext context;
  context.Resize(plain.num_tracks());
  SamplingJob job;
  job.skeleton = &rig;
  job.clip = &plain;
  job.context = &context;
  job.time = 0.77f;
  job.output = fast;
  ASSERT_TRUE(job.Run());
  job.clip = &prepared;
  job.context = &reference_context;
  job.output = reference;
  job.reference = true;
  ASSERT_TRUE(job.Run());
  for (size_t i = 0; i < 14; ++i) {
    ASSERT_EQ(fast[i].rotation, reference[i].rotation);
    ASSERT_EQ(fast[i].translation, reference[i].translation);
  }
}

TEST(KeyPoses, AnyCursorHintGivesTheSameSample) {
  const Skeleton rig = testing::MakeBranchingRig(6);
  Clip clip = MixedClip(rig);
  PrepareClip(clip, rig);
  SamplingContext fresh, stale;
  fresh.Resize(clip.num_tracks());
  stale.Resize(clip.num_tracks());
  std::vector<Transform> expected(6), actual(6);
  std::mt19937 rng(4);
  for (float t = 0.0f; t < 1.6f; t += 0.013f) {
    for (uint32_t& c : stale.cursors) c = rng() % 40;
    std::fill(fresh.cursors.begin(), fresh.cursors.end(), 0u);
    SamplingJob job;
    job.skeleton = &rig;
    job.clip = &clip;
    job.time = t;
    job.context = &fresh;
    job.output = expected;
    ASSERT_TRUE(job.Run());
    job.context = &stale;
    job.output = actual;
    ASSERT_TRUE(job.Run());
    for (size_t i = 0; i < 6; ++i) {
      ASSERT_EQ(std::memcmp(&expected[i], &actual[i], sizeof(Transform)), 0) << t << " " << i;
    }
  }
}

TEST(KeyPoses, PrepareIsIdempotentAndValidateRefusesStaleKeyPoses) {
  const Skeleton rig = testing::MakeBranchingRig(8);
  Clip clip = MixedClip(rig);
  PrepareClip(clip, rig);
  Clip again = clip;
  PrepareClip(again, rig);
  EXPECT_EQ(again.tracks.size(), clip.tracks.size());
  EXPECT_EQ(again.times, clip.times);
  EXPECT_EQ(std::memcmp(again.key_poses.poses.data(), clip.key_poses.poses.data(),
                        clip.key_poses.poses.size() * sizeof(Transform)),
            0);
  EXPECT_EQ(again.key_poses.other_tracks, clip.key_poses.other_tracks);

  Clip stale = clip;
  stale.values[stale.tracks[0].first_value] += 0.5f;  // a key changed after PrepareClip
  EXPECT_NE(stale.Validate(rig).find("key_poses do not match"), std::string::npos);
  Skeleton other = rig;
  other.rest_pose[7].scale = glm::vec3(2.0f);  // prepared for another rest pose
  EXPECT_NE(clip.Validate(other).find("key_poses"), std::string::npos);
  ShareKeyTimes(stale);  // drops the key poses: sampled track by track again
  EXPECT_EQ(stale.key_poses.num_keys, 0u);
  EXPECT_EQ(stale.Validate(rig), "");
  // Clips without LINEAR transform tracks have no key poses.
  Clip steps;
  AddTrack(steps, 1, TrackPath::kTranslation, Interpolation::kStep, {0.0f, 1.0f},
           {0, 0, 0, 1, 1, 1});
  PrepareClip(steps, rig);
  EXPECT_EQ(steps.key_poses.num_keys, 0u);
  EXPECT_EQ(steps.Validate(rig), "");
}

}  // namespace
}  // namespace posecast::anim
