// InterpolationTest (Khronos): all nine samplers, imported and sampled through SampleTrack,
// checked against hand computations at chosen times and against a reference evaluation of the
// glTF spec formulas (written here in double precision, independent of anim/sampling_job.cc).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/sampling_job.h"
#include "test_support.h"

namespace posecast::anim::import {
namespace {

using ::posecast::testing::SharedDir;

class InterpolationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    POSECAST_REQUIRE_SHARED("assets");
    std::string error;
    ASSERT_TRUE(ImportFile(SharedDir() / "assets" / "interpolation_test.gltf", &asset_, &error))
        << error;
  }

  const Clip& ClipNamed(const std::string& name) {
    for (const Clip& c : asset_.nodes.clips) {
      if (c.name == name) return c;
    }
    ADD_FAILURE() << "no clip " << name;
    return asset_.nodes.clips.at(0);
  }

  static std::vector<float> Sample(const Clip& clip, float t) {
    const Track& track = clip.tracks.at(0);
    std::vector<float> out(track.width);
    uint32_t cursor = 0;
    SampleTrack(clip, track, t, cursor, out.data());
    return out;
  }

  Asset asset_;
};

// Element e (width floats) of key k; for cubic splines part 0 = in-tangent, 1 = value, 2 = out.
std::vector<double> Element(const Clip& clip, const Track& track, uint32_t k, int part) {
  const uint32_t per_key = track.interpolation == Interpolation::kCubicSpline ? 3 : 1;
  const uint32_t e = k * per_key + (per_key == 3 ? static_cast<uint32_t>(part) : 0);
  std::vector<double> out(track.width);
  for (uint32_t i = 0; i < track.width; ++i)
    out[i] = clip.values[track.first_value + e * track.width + i];
  return out;
}

// glTF 2.0 spec, Appendix C, in doubles.
std::vector<double> Reference(const Clip& clip, const Track& track, double t) {
  const float* times = &clip.times[track.first_key];
  const uint32_t n = track.num_keys;
  if (t <= times[0]) return Element(clip, track, 0, 1);
  if (t >= times[n - 1]) return Element(clip, track, n - 1, 1);
  uint32_t k = 0;
  while (!(t >= times[k] && t < times[k + 1])) ++k;
  const double t0 = times[k], t1 = times[k + 1], dt = t1 - t0, s = (t - t0) / dt;
  const std::vector<double> a = Element(clip, track, k, 1), b = Element(clip, track, k + 1, 1);
  std::vector<double> out(a.size());
  const bool rotation = track.path == TrackPath::kRotation;
  switch (track.interpolation) {
    case Interpolation::kStep:
      return a;
    case Interpolation::kLinear: {
      if (!rotation) {
        for (size_t i = 0; i < a.size(); ++i) out[i] = a[i] + s * (b[i] - a[i]);
        return out;
      }
      double dot = 0.0;
      for (size_t i = 0; i < 4; ++i) dot += a[i] * b[i];
      std::vector<double> bb = b;
      if (dot < 0.0) {  // the short way
        dot = -dot;
        for (double& v : bb) v = -v;
      }
      const double angle = std::acos(std::min(1.0, dot));
      const double wa = angle < 1e-9 ? 1.0 - s : std::sin((1.0 - s) * angle) / std::sin(angle);
      const double wb = angle < 1e-9 ? s : std::sin(s * angle) / std::sin(angle);
      for (size_t i = 0; i < 4; ++i) out[i] = wa * a[i] + wb * bb[i];
      return out;
    }
    case Interpolation::kCubicSpline: {
      const std::vector<double> out_tangent = Element(clip, track, k, 2);
      const std::vector<double> in_tangent = Element(clip, track, k + 1, 0);
      const double s2 = s * s, s3 = s2 * s;
      for (size_t i = 0; i < a.size(); ++i) {
        out[i] = (2 * s3 - 3 * s2 + 1) * a[i] + (s3 - 2 * s2 + s) * dt * out_tangent[i] +
                 (-2 * s3 + 3 * s2) * b[i] + (s3 - s2) * dt * in_tangent[i];
      }
      if (rotation) {
        double len = 0.0;
        for (double v : out) len += v * v;
        for (double& v : out) v /= std::sqrt(len);
      }
      return out;
    }
  }
  return out;
}

TEST_F(InterpolationTest, EveryChannelMatchesTheSpecFormulas) {
  ASSERT_EQ(asset_.nodes.clips.size(), 9u);
  for (const Clip& clip : asset_.nodes.clips) {
    SCOPED_TRACE(clip.name);
    ASSERT_EQ(clip.num_tracks(), 1);
    const Track& track = clip.tracks[0];
    std::vector<double> times = {-1.0, 0.0, 5.0};
    for (uint32_t k = 0; k < track.num_keys; ++k) {
      const double key = clip.times[track.first_key + k];
      times.push_back(key);  // exactly at a key
      if (k + 1 < track.num_keys) {
        const double next = clip.times[track.first_key + k + 1];
        for (double f : {0.1, 0.25, 0.5, 0.9}) times.push_back(key + f * (next - key));
      }
    }
    for (double t : times) {
      const std::vector<float> got = Sample(clip, static_cast<float>(t));
      const std::vector<double> want = Reference(clip, track, static_cast<float>(t));
      ASSERT_EQ(got.size(), want.size());
      double sign = 1.0;
      if (track.path == TrackPath::kRotation) {
        double dot = 0.0;
        for (size_t i = 0; i < 4; ++i) dot += got[i] * want[i];
        sign = dot < 0.0 ? -1.0 : 1.0;  // q and -q are the same rotation
      }
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_NEAR(got[i], sign * want[i], 2e-5) << "t=" << t << " component " << i;
      }
    }
  }
}

TEST_F(InterpolationTest, HandComputedValues) {
  // Step Scale: keys 1, 0.5, 1, 0.5, 1 at 0.0417, 0.4167, 0.875, 1.25, 1.6667.
  const Clip& step_scale = ClipNamed("Step Scale");
  EXPECT_FLOAT_EQ(Sample(step_scale, 0.0f)[0], 1.0f);  // before the first key: first holds
  EXPECT_FLOAT_EQ(Sample(step_scale, 0.5f)[0], 0.5f);  // previous key holds
  EXPECT_FLOAT_EQ(Sample(step_scale, 0.86f)[0], 0.5f);
  const float key2 = step_scale.times[step_scale.tracks[0].first_key + 2];
  EXPECT_FLOAT_EQ(Sample(step_scale, key2)[0], 1.0f);  // exactly at a key: that key
  EXPECT_FLOAT_EQ(Sample(step_scale, 9.0f)[0], 1.0f);  // after the last key: last holds

  // Linear Rotation: key 0 identity, key 1 = -45 deg about z. Halfway = -22.5 deg about z.
  const Clip& linear_rotation = ClipNamed("Linear Rotation");
  const float* lt = &linear_rotation.times[linear_rotation.tracks[0].first_key];
  std::vector<float> q = Sample(linear_rotation, 0.5f * (lt[0] + lt[1]));
  const double half = 22.5 * M_PI / 180.0 / 2.0;
  EXPECT_NEAR(q[0], 0.0, 1e-6);
  EXPECT_NEAR(q[1], 0.0, 1e-6);
  EXPECT_NEAR(q[2], -std::sin(half), 1e-5);
  EXPECT_NEAR(q[3], std::cos(half), 1e-5);
  // The last key is a 180 degree turn (0,0,-1,0): held after the end.
  q = Sample(linear_rotation, 10.0f);
  EXPECT_NEAR(std::fabs(q[2]), 1.0, 1e-6);

  // Step Translation: y keys 6.6652, 10, 6, 10, 6 at 0, 0.4583, 0.8333, 1.2917, 1.7083.
  const Clip& step_translation = ClipNamed("Step Translation");
  EXPECT_NEAR(Sample(step_translation, 0.4f)[1], 6.6652, 1e-4);
  EXPECT_NEAR(Sample(step_translation, 0.5f)[1], 10.0, 1e-6);

  // Linear Translation: y from 6.621 to 10 over the first interval; halfway is the mean.
  const Clip& linear_translation = ClipNamed("Linear Translation");
  const float* tt = &linear_translation.times[linear_translation.tracks[0].first_key];
  EXPECT_NEAR(Sample(linear_translation, 0.5f * (tt[0] + tt[1]))[1], 0.5 * (6.621 + 10.0), 1e-3);

  // CubicSpline Translation: the file's tangents are zero around the first interval, so the
  // Hermite basis at s = 0.5 gives exactly the mean of the two values (y 6.6401 and 10).
  const Clip& cubic_translation = ClipNamed("CubicSpline Translation");
  const Track& ct = cubic_translation.tracks[0];
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(Element(cubic_translation, ct, 0, 2)[static_cast<size_t>(i)], 0.0);
    ASSERT_EQ(Element(cubic_translation, ct, 1, 0)[static_cast<size_t>(i)], 0.0);
  }
  const float* ctt = &cubic_translation.times[ct.first_key];
  EXPECT_NEAR(Sample(cubic_translation, 0.5f * (ctt[0] + ctt[1]))[1], 0.5 * (6.6401 + 10.0), 1e-3);
  // At s = 0.25 with zero tangents: h00 = 2s^3 - 3s^2 + 1 = 0.84375, h01 = 0.15625.
  EXPECT_NEAR(Sample(cubic_translation, ctt[0] + 0.25f * (ctt[1] - ctt[0]))[1],
              0.84375 * 6.6401 + 0.15625 * 10.0, 1e-3);

  // "Linear Scale" is declared CUBICSPLINE in the file: trust the file.
  EXPECT_EQ(ClipNamed("Linear Scale").tracks[0].interpolation, Interpolation::kCubicSpline);
}

}  // namespace
}  // namespace posecast::anim::import
